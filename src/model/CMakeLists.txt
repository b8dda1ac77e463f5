# Model concern: configs and every HA2G network, one block per file (no file I/O besides reading YAML configs).
ha2g_add_lib(ha2g_model SOURCES
  config.cpp
  model_size.cpp
  gru.cpp
  audio_encoder.cpp
  text_encoder.cpp
  generator.cpp
  discriminator.cpp
  motion_ae.cpp
  ha2g_model.cpp
  forward.cpp
  weights.cpp
  DEPS ha2g_skeleton ha2g_common yaml-cpp)
