ha2g_add_lib(ha2g_io SOURCES safetensors.cpp npy.cpp npz.cpp zip_reader.cpp zip_writer.cpp pickle.cpp DEPS ha2g_common PkgConfig::LIBZIP)
