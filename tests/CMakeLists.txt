# GoogleTest suites, one executable per concern (test_<concern>.cpp), registered with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)
set(HA2G_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "shared/ folder with parity fixtures and data")
if(HA2G_SANITIZE)
  # Only the parser tests, linked against the sanitized parser library of fuzz/ (ha2g_parsers).
  add_executable(test_parsers test_parsers.cpp testing.cpp)
  target_link_libraries(test_parsers PRIVATE ha2g_parsers GTest::gtest GTest::gtest_main)
  target_include_directories(test_parsers PRIVATE ${CMAKE_SOURCE_DIR}/fuzz)
  target_precompile_headers(test_parsers REUSE_FROM ha2g_parsers)
  target_compile_options(test_parsers PRIVATE ${HA2G_SANITIZE_FLAGS})
  target_link_options(test_parsers PRIVATE ${HA2G_SANITIZE_FLAGS})
  target_compile_definitions(test_parsers PRIVATE HA2G_SANITIZED=1 HA2G_SHARED_DIR="${HA2G_SHARED_DIR}"
    HA2G_SOURCE_DIR="${CMAKE_SOURCE_DIR}" HA2G_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(test_parsers DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600 ENVIRONMENT "${HA2G_SANITIZE_ENV}"
                       DISCOVERY_EXTRA_ARGS "")
  return()
endif()
# The shared helpers are compiled once for every suite.
add_library(ha2g_testing STATIC testing.cpp)
target_precompile_headers(ha2g_testing REUSE_FROM ha2g_pch)
target_link_libraries(ha2g_testing PUBLIC ha2g_pch GTest::gtest)
target_include_directories(ha2g_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(ha2g_testing PUBLIC HA2G_SHARED_DIR="${HA2G_SHARED_DIR}"
  HA2G_SOURCE_DIR="${CMAKE_SOURCE_DIR}" HA2G_BINARY_DIR="${CMAKE_BINARY_DIR}")
file(GLOB HA2G_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${HA2G_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_precompile_headers(${name} REUSE_FROM ha2g_pch)
  if(name STREQUAL "test_parsers")  # the parsers and what they need only (also built sanitized, above)
    target_link_libraries(${name} PRIVATE ha2g_testing ha2g_pch ha2g_convert ha2g_data ha2g_modelfile ha2g_model ha2g_text
                          ha2g_skeleton ha2g_io ha2g_common GTest::gtest GTest::gtest_main)
  else()
    target_link_libraries(${name} PRIVATE ha2g_testing ha2g_pch ${HA2G_LIBS} GTest::gtest GTest::gtest_main)
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/fuzz)  # crafted-input builders
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
