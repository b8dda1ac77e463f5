# Model files: our safetensors model format (HA2GModel, FGD nets) with strict loading and atomic writes;
# below train/, infer/, eval/ and convert/ so none of them needs the others to read a model.
ha2g_add_lib(ha2g_modelfile SOURCES model_file.cpp model_meta.cpp DEPS ha2g_baselines ha2g_model ha2g_io ha2g_skeleton ha2g_common)
# The source tree's models/ is one of the places a default model is looked for (default_model_path).
target_compile_definitions(ha2g_modelfile PRIVATE HA2G_SOURCE_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")
