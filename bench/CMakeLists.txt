# Benchmarks (not tests): bench_*.cpp, each a standalone program.
file(GLOB HA2G_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
set(bench_libs ${HA2G_LIBS})
foreach(src ${HA2G_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_precompile_headers(${name} REUSE_FROM ha2g_pch)
  target_link_libraries(${name} PRIVATE ha2g_pch ${bench_libs} CLI11::CLI11)
endforeach()
