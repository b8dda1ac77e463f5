# Evaluation: metrics (FGD, Beat Consistency, Diversity) and the evaluation protocol (plots are drawn by render/).
ha2g_add_lib(ha2g_eval SOURCES metrics.cpp beat.cpp evaluator.cpp compare.cpp
  DEPS ha2g_baselines ha2g_model ha2g_data ha2g_audio ha2g_text ha2g_skeleton ha2g_common)
