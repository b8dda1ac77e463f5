# User studies: the blinded design and its key, the participants' HTML forms, the videos, and the scoring
# (mean ± CI, Wilcoxon signed-rank).
ha2g_add_lib(ha2g_study SOURCES design.cpp stats.cpp form.cpp score.cpp make.cpp
  DEPS ha2g_render ha2g_common)
