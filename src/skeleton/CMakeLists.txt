ha2g_add_lib(ha2g_skeleton SOURCES skeleton.cpp tables.cpp DEPS ha2g_common)
