# Datasets: LMDB store, filters, building from clips, statistics, batch loader, synthetic corpus.
set(data_deps ha2g_motion ha2g_skeleton ha2g_io ha2g_text ha2g_common PkgConfig::LMDB Threads::Threads)
ha2g_add_lib(ha2g_data SOURCES store.cpp lmdb_check.cpp manifest.cpp verify.cpp filters.cpp build.cpp beat2.cpp clip_io.cpp loader.cpp synth.cpp DEPS ha2g_asr ha2g_audio ${data_deps})
