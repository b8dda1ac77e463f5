# Media in: any audio or video container FFmpeg reads (speech as an audio/ source, video frames by time).
ha2g_add_lib(ha2g_media SOURCES container.cpp audio_input.cpp video_input.cpp
  DEPS ha2g_audio ha2g_common PkgConfig::FFMPEG)
