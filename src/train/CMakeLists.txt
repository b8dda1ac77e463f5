# Training: losses, one training iteration, resumable training state and the trainer loops (no rendering).
ha2g_add_lib(ha2g_train SOURCES losses.cpp train_step.cpp checkpoint.cpp trainer.cpp
  train_seq2seq.cpp train_speech2gesture.cpp train_embed.cpp train_trimodal.cpp train_baseline.cpp trainer_common.cpp
  DEPS ha2g_eval ha2g_data ha2g_modelfile ha2g_text ha2g_baselines ha2g_model ha2g_io ha2g_skeleton ha2g_common)
