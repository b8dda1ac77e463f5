# Outputs people look at: motion files (JSON/NPY), BVH, skeleton drawing, MP4 video, PNG line plots.
ha2g_add_lib(ha2g_render SOURCES motion.cpp motion_stream.cpp bvh.cpp draw.cpp video.cpp plot.cpp side_by_side.cpp
  DEPS ha2g_media ha2g_audio ha2g_motion ha2g_skeleton ha2g_io ha2g_common PkgConfig::CAIRO PkgConfig::FFMPEG)
