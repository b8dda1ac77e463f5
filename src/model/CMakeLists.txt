# Model concern: configs and every HA2G network (no file I/O besides reading YAML configs).
ha2g_add_lib(ha2g_model SOURCES
  config.cpp
  audio_encoder.cpp
  text_generator.cpp
  discriminator.cpp
  cascade.cpp
  weights.cpp
  DEPS ha2g_skeleton ha2g_common yaml-cpp)
