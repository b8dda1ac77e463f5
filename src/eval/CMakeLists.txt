# Evaluation: metrics (FGD, Beat Consistency, Diversity), the sweep plot and the evaluation protocol.
ha2g_add_lib(ha2g_eval SOURCES metrics.cpp beat.cpp plot.cpp evaluator.cpp
  DEPS ha2g_model ha2g_data ha2g_audio ha2g_text ha2g_skeleton ha2g_common PkgConfig::CAIRO)
