ha2g_add_lib(ha2g_io SOURCES safetensors.cpp npy.cpp DEPS ha2g_common)
