# The parity harness checks every concern below it (app/ is the only one above).
set(parity_deps ${HA2G_LIBS})
list(REMOVE_ITEM parity_deps ha2g_parity ha2g_app)
ha2g_add_lib(ha2g_parity SOURCES parity.cpp registry.cpp check_audio.cpp check_pose.cpp check_model.cpp
  check_train.cpp check_infer.cpp check_eval.cpp check_import.cpp
  check_baselines.cpp train_checks.cpp DEPS ${parity_deps})
