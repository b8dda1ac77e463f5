# Inference concern: long-audio synthesis (chunking, seeds, blending). Writes no files: app/ does.
ha2g_add_lib(ha2g_infer SOURCES generate.cpp generate_baseline.cpp
  DEPS ha2g_baselines ha2g_model ha2g_audio ha2g_text ha2g_skeleton ha2g_common)
