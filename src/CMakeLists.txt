# One static library per concern, in dependency order (a concern may use only those listed before it),
# then the CLI. A folder joins the build by being listed here and having a CMakeLists.txt; HA2G_LIBS (the
# libraries that exist) is what the CLI, the tests, the parity harness and the benchmarks link.
set(HA2G_CONCERNS common io skeleton motion audio media text asr model baselines modelfile data infer eval render train convert parity app study serve)
set(HA2G_LIBS "")
foreach(concern ${HA2G_CONCERNS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${concern}/CMakeLists.txt)
    add_subdirectory(${concern})
    list(APPEND HA2G_LIBS ha2g_${concern})
  endif()
endforeach()
set(HA2G_LIBS ${HA2G_LIBS} PARENT_SCOPE)
add_subdirectory(cli)
