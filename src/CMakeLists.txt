# One static library per concern (built only when the folder has a CMakeLists.txt), then the CLI.
foreach(concern common io skeleton audio text model data train infer eval render convert parity)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${concern}/CMakeLists.txt)
    add_subdirectory(${concern})
  endif()
endforeach()
add_subdirectory(cli)
