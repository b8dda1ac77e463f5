# The HTTP server of `ha2g serve`: routes, limits, job queue, streaming, results, metrics, the page's files.
ha2g_add_lib(ha2g_serve SOURCES server.cpp request.cpp work_queue.cpp results.cpp metrics.cpp assets.cpp
  DEPS ha2g_app ha2g_render ha2g_media ha2g_text ha2g_audio ha2g_skeleton ha2g_common PkgConfig::HTTPLIB Threads::Threads)
# The source tree's web/ is one of the places the page is looked for (assets.cpp).
target_compile_definitions(ha2g_serve PRIVATE HA2G_SOURCE_WEB_DIR="${CMAKE_SOURCE_DIR}/web")
