# Audio front-end: wav I/O (libsndfile), resampy/soxr resampling, librosa-compatible mel/dB/onsets.
ha2g_add_lib(ha2g_audio SOURCES stream.cpp wav.cpp resample.cpp features.cpp
  DEPS ha2g_common PkgConfig::SNDFILE PkgConfig::SOXR Threads::Threads)
# Bit-faithful float32 accumulation needs separate multiply and add (no FMA contraction).
target_compile_options(ha2g_audio PRIVATE -ffp-contract=off)
