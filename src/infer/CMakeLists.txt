# Inference concern: model files, long-audio synthesis. Plain source list: append new files below.
ha2g_add_lib(ha2g_infer SOURCES
  model_file.cpp
  generate.cpp
  pipeline.cpp
  DEPS ha2g_model ha2g_audio ha2g_text ha2g_render ha2g_io ha2g_skeleton ha2g_common)
# The source tree's models/ is one of the places a default model is looked for (generate.cpp).
target_compile_definitions(ha2g_infer PRIVATE HA2G_SOURCE_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")
