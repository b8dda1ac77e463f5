# Convert concern: published (PyTorch .bin) checkpoints → our model / FGD-net files.
ha2g_add_lib(ha2g_convert SOURCES published.cpp import.cpp DEPS ha2g_modelfile ha2g_model ha2g_io ha2g_common)
