# GoogleTest suites, one executable per concern (test_<concern>.cpp), registered with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)
set(HA2G_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "shared/ folder with parity fixtures and data")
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
  target_link_libraries(${name} PRIVATE ha2g_testing ha2g_pch ${HA2G_LIBS} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
