# Evaluation metrics (FGD, Beat Consistency, Diversity) and the evaluation protocol.
ha2g_add_lib(ha2g_eval SOURCES metrics.cpp beat.cpp plot.cpp DEPS ha2g_skeleton ha2g_common PkgConfig::CAIRO)
