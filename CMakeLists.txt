# ha2g: HA2G co-speech gesture generation on LibTorch — top-level build.
cmake_minimum_required(VERSION 3.18)
project(ha2g VERSION 0.1.0 LANGUAGES CXX)

# C++20; the clang libFuzzer build uses 17 (clang 14 + libstdc++ 12 reject torch headers in C++20 mode).
if(NOT DEFINED CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 20)
endif()
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
option(HA2G_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HA2G_BUILD_BENCH "Build benchmarks" ON)
option(HA2G_BUILD_FUZZ "Build fuzz targets (needs clang with libFuzzer)" OFF)
# ASan + UBSan build of the parsers of outside files: test_parsers and the fuzz drivers, compiled from the
# parser sources with the sanitizers (GCC or clang); nothing else is built in such a build folder.
option(HA2G_SANITIZE "Build only the parser tests and fuzz drivers, with AddressSanitizer + UBSan" OFF)
if(HA2G_SANITIZE)
  set(HA2G_BUILD_FUZZ ON)
  set(HA2G_BUILD_BENCH OFF)
  set(HA2G_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
  # LibTorch is not instrumented and keeps its allocations to exit: leaks are not what this build checks.
  set(HA2G_SANITIZE_ENV ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1)
endif()

# Debian's libtorch-dev by default; any LibTorch >= 1.13 (CUDA too) through CMAKE_PREFIX_PATH.
find_package(Torch REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(SOXR REQUIRED IMPORTED_TARGET soxr)
pkg_check_modules(LMDB REQUIRED IMPORTED_TARGET lmdb)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale libswresample)
pkg_check_modules(POCKETSPHINX REQUIRED pocketsphinx sphinxbase)
# `ha2g serve`: Debian's cpp-httplib is a compiled library; its pkg-config flags select the build's ABI.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_path(ESPEAK_INCLUDE_DIR espeak-ng/speak_lib.h REQUIRED)
find_library(ESPEAK_LIBRARY espeak-ng REQUIRED)

# Torch's CMake config puts -D_GLIBCXX_USE_CXX11_ABI etc. in TORCH_CXX_FLAGS.
set(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} ${TORCH_CXX_FLAGS}")

# One precompiled header for torch/torch.h, reused by every library so a clean build compiles it once.
add_library(ha2g_pch OBJECT src/common/pch.cpp)
target_link_libraries(ha2g_pch PUBLIC ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json)
target_include_directories(ha2g_pch PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
target_precompile_headers(ha2g_pch PUBLIC <torch/torch.h> <nlohmann/json.hpp> <string> <vector> <map>)

# ha2g_add_lib(name sources... [DEPS libs...]): one static library per concern.
function(ha2g_add_lib name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${A_SOURCES})
  target_precompile_headers(${name} REUSE_FROM ha2g_pch)
  target_link_libraries(${name} PUBLIC ha2g_pch ${A_DEPS})
endfunction()

configure_file(src/common/version.h.in ${CMAKE_BINARY_DIR}/generated/ha2g/version.h @ONLY)

add_subdirectory(src)

# `cmake --install build --prefix P`: P/bin/ha2g finds the default model and the page under P/share/ha2g.
install(TARGETS ha2g RUNTIME DESTINATION bin)
install(DIRECTORY models/ DESTINATION share/ha2g/models)
install(DIRECTORY web/ DESTINATION share/ha2g/web)

if(HA2G_BUILD_TESTS OR HA2G_BUILD_FUZZ)
  enable_testing()
endif()
# fuzz/ before tests/: the sanitized test_parsers reuses fuzz/'s parser library and its precompiled header.
if(HA2G_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(HA2G_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(HA2G_BUILD_BENCH)
  add_subdirectory(bench)
endif()
