# The one CLI: every cmd_*.cpp here is a subcommand that registers itself.
file(GLOB HA2G_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(ha2g main.cpp ${HA2G_CMD_SOURCES})
target_precompile_headers(ha2g REUSE_FROM ha2g_pch)
target_link_libraries(ha2g PRIVATE ha2g_pch ${HA2G_LIBS} CLI11::CLI11)
set_target_properties(ha2g PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
