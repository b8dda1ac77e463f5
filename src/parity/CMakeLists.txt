# The parity harness links every concern it checks (only those already built).
set(parity_deps ha2g_io ha2g_common)
foreach(l ha2g_skeleton ha2g_audio ha2g_text ha2g_model ha2g_data ha2g_train ha2g_infer ha2g_eval ha2g_render ha2g_convert)
  if(TARGET ${l})
    list(APPEND parity_deps ${l})
  endif()
endforeach()
ha2g_add_lib(ha2g_parity SOURCES parity.cpp registry.cpp check_audio.cpp check_pose.cpp check_model.cpp
  check_train.cpp check_infer.cpp check_eval.cpp check_import.cpp DEPS ${parity_deps})
