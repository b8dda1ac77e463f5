# Application pipelines shared by the CLI, the server and the benchmarks: model loading, generation and
# writing the outputs (JSON / NPY / BVH / MP4). The layer above infer/ and render/.
ha2g_add_lib(ha2g_app SOURCES pipeline.cpp words.cpp motion_convert.cpp build_info.cpp
  DEPS ha2g_asr ha2g_infer ha2g_modelfile ha2g_render ha2g_media ha2g_motion ha2g_model ha2g_audio ha2g_text ha2g_skeleton ha2g_common
       ${CMAKE_DL_LIBS})
