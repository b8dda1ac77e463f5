# Training: losses, one training iteration, checkpoints and the trainer loops.
ha2g_add_lib(ha2g_train SOURCES losses.cpp train_step.cpp DEPS ha2g_model ha2g_skeleton ha2g_common)
