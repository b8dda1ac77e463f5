ha2g_add_lib(ha2g_common SOURCES error.cpp atomic_file.cpp progress.cpp runtime.cpp yaml.cpp DEPS Threads::Threads yaml-cpp)
