# Fuzz targets for the parsers of outside files (enable with -DHA2G_BUILD_FUZZ=ON).
# With clang (-DCMAKE_CXX_COMPILER=clang++) each target is a libFuzzer binary with ASan + UBSan; with
# other compilers it links driver.cpp, a small replay + mutation loop, so CTest can still run it.
# Adding a target is one line:  ha2g_add_fuzz(<name> [TORCH] [MAX_LEN n] [SOURCES sources...] [LIBS libraries...])
# (<name>.cpp defines LLVMFuzzerTestOneInput and, optionally, seeds through fuzz/seeds.h). Every target links
# ha2g_parsers, the parser sources below compiled once with the fuzzing/sanitizer flags; SOURCES adds
# sources only that target needs. TORCH links LibTorch (and compiles as C++17 under clang: LibTorch 1.13's
# headers do not build with clang in C++20).
# CTest runs each target as <name>_seeds (writes its generated seeds), <name>_run (fuzzes them
# for HA2G_FUZZ_RUNS iterations / HA2G_FUZZ_SECONDS, with the realistic resource limits
# below: an out-of-memory or a slow input fails the test) and, when fuzz/regressions/<name>/ exists,
# <name>_regressions (replays every minimised crash found so far). scripts/fuzz_long.sh does long runs.
enable_testing()
# Bounded twice so CI's total stays small: at most HA2G_FUZZ_RUNS inputs or HA2G_FUZZ_SECONDS per target.
set(HA2G_FUZZ_RUNS 3000 CACHE STRING "Iterations per fuzz target in the CTest run")
set(HA2G_FUZZ_SECONDS 20 CACHE STRING "Seconds per fuzz target in the CTest run (at most)")
set(HA2G_FUZZ_LIMITS -rss_limit_mb=2048 -timeout=10)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(HA2G_FUZZ_LIB_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g -O1)
  set(HA2G_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
  set(HA2G_FUZZ_LIBFUZZER ON)
else()
  set(HA2G_FUZZ_LIB_FLAGS ${HA2G_SANITIZE_FLAGS})
  set(HA2G_FUZZ_FLAGS ${HA2G_SANITIZE_FLAGS})
  set(HA2G_FUZZ_LIBFUZZER OFF)
  message(STATUS "fuzz: ${CMAKE_CXX_COMPILER_ID} has no libFuzzer; building replay drivers (use clang++ to fuzz)")
endif()
set(HA2G_SRC ${CMAKE_SOURCE_DIR}/src)

# `cmake --build <dir> --target fuzzers` builds every fuzz target and nothing else.
add_custom_target(fuzzers)

# The parsers of outside files and what they need, compiled once for every target (and for the sanitized
# test_parsers of -DHA2G_SANITIZE=ON).
set(HA2G_PARSER_SOURCES
  ${HA2G_SRC}/common/error.cpp ${HA2G_SRC}/common/atomic_file.cpp ${HA2G_SRC}/common/progress.cpp ${HA2G_SRC}/common/yaml.cpp
  ${HA2G_SRC}/io/safetensors.cpp ${HA2G_SRC}/io/npy.cpp ${HA2G_SRC}/io/zip_reader.cpp ${HA2G_SRC}/io/pickle.cpp
  ${HA2G_SRC}/skeleton/skeleton.cpp ${HA2G_SRC}/skeleton/tables.cpp
  ${HA2G_SRC}/text/words.cpp ${HA2G_SRC}/text/words_write.cpp ${HA2G_SRC}/text/vocab.cpp
  ${HA2G_SRC}/model/config.cpp ${HA2G_SRC}/model/model_size.cpp
  ${HA2G_SRC}/modelfile/model_meta.cpp
  ${HA2G_SRC}/data/store.cpp ${HA2G_SRC}/data/lmdb_check.cpp ${HA2G_SRC}/data/manifest.cpp ${HA2G_SRC}/data/verify.cpp
  ${HA2G_SRC}/convert/published.cpp)
if(HA2G_FUZZ_LIBFUZZER OR HA2G_SANITIZE)
  add_library(ha2g_parsers STATIC ${HA2G_PARSER_SOURCES})
  target_include_directories(ha2g_parsers PUBLIC ${HA2G_SRC} ${CMAKE_BINARY_DIR}/generated)
  target_link_libraries(ha2g_parsers PUBLIC ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json yaml-cpp
                        PkgConfig::LIBZIP PkgConfig::LMDB Threads::Threads)
  target_compile_options(ha2g_parsers PRIVATE ${HA2G_FUZZ_LIB_FLAGS})
  if(HA2G_FUZZ_LIBFUZZER)
    set_target_properties(ha2g_parsers PROPERTIES CXX_STANDARD 17)
  endif()
  # torch/torch.h precompiled once with these flags (most of each compile); the targets reuse it.
  target_precompile_headers(ha2g_parsers PRIVATE <torch/torch.h> <nlohmann/json.hpp> <string> <vector> <map>)
else()
  # Plain GCC build (the replay drivers of the main build): the project's own libraries, nothing recompiled.
  add_library(ha2g_parsers INTERFACE)
  target_link_libraries(ha2g_parsers INTERFACE ha2g_convert ha2g_data ha2g_modelfile ha2g_model ha2g_text ha2g_skeleton
                        ha2g_io ha2g_common)
endif()

# The sanitizer build (-DHA2G_SANITIZE=ON) only needs the library for test_parsers (tests/CMakeLists.txt);
# the fuzz targets themselves run under ASan + UBSan in the clang libFuzzer build.
if(HA2G_SANITIZE)
  return()
endif()

function(ha2g_add_fuzz name)
  cmake_parse_arguments(A "TORCH" "MAX_LEN" "SOURCES;LIBS" ${ARGN})
  if(NOT A_MAX_LEN)
    set(A_MAX_LEN 65536)
  endif()
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp ${A_SOURCES})
  add_dependencies(fuzzers ${name})
  target_link_libraries(${name} PRIVATE ha2g_parsers ${A_LIBS})
  if(A_TORCH OR HA2G_FUZZ_LIBFUZZER)
    target_link_libraries(${name} PRIVATE ${TORCH_LIBRARIES})
    if(HA2G_FUZZ_LIBFUZZER)
      set_target_properties(${name} PROPERTIES CXX_STANDARD 17)
    endif()
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
  # Compiled with the library's flags (so its precompiled header fits); libFuzzer's main comes in at link.
  target_compile_options(${name} PRIVATE ${HA2G_FUZZ_LIB_FLAGS})
  target_link_options(${name} PRIVATE ${HA2G_FUZZ_FLAGS})
  if(HA2G_FUZZ_LIBFUZZER)
    target_precompile_headers(${name} REUSE_FROM ha2g_parsers)
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/driver.cpp)
    # Plain GCC drivers (the main build): the project's precompiled torch header, as the libraries use.
    target_precompile_headers(${name} REUSE_FROM ha2g_pch)
    target_link_libraries(${name} PRIVATE ha2g_pch)
  endif()
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${corpus})
  set(env ${CMAKE_COMMAND} -E env ${HA2G_SANITIZE_ENV})
  add_test(NAME ${name}_seeds COMMAND ${env} HA2G_FUZZ_WRITE_SEEDS=${corpus} $<TARGET_FILE:${name}> -runs=0)
  set_tests_properties(${name}_seeds PROPERTIES FIXTURES_SETUP ${name}_corpus)
  add_test(NAME ${name}_run
           COMMAND ${env} $<TARGET_FILE:${name}> -runs=${HA2G_FUZZ_RUNS} -seed=1 -max_len=${A_MAX_LEN} -max_total_time=${HA2G_FUZZ_SECONDS}
                   ${HA2G_FUZZ_LIMITS} ${corpus})
  set_tests_properties(${name}_run PROPERTIES FIXTURES_REQUIRED ${name}_corpus TIMEOUT 300)
  set(regress ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  if(IS_DIRECTORY ${regress})
    # -runs=0: every file once, no mutation (libFuzzer and the driver agree on this).
    add_test(NAME ${name}_regressions COMMAND ${env} $<TARGET_FILE:${name}> -runs=0 ${HA2G_FUZZ_LIMITS} ${regress})
    set_tests_properties(${name}_regressions PROPERTIES TIMEOUT 300)
  endif()
endfunction()

set(HA2G_FUZZ_AUDIO ${HA2G_SRC}/audio/wav.cpp ${HA2G_SRC}/audio/stream.cpp ${HA2G_SRC}/audio/resample.cpp)
ha2g_add_fuzz(fuzz_wav SOURCES ${HA2G_FUZZ_AUDIO} LIBS PkgConfig::SNDFILE PkgConfig::SOXR Threads::Threads)
ha2g_add_fuzz(fuzz_media SOURCES ${HA2G_SRC}/media/container.cpp ${HA2G_SRC}/media/audio_input.cpp
              ${HA2G_SRC}/media/video_input.cpp ${HA2G_FUZZ_AUDIO}
              LIBS PkgConfig::FFMPEG PkgConfig::SNDFILE PkgConfig::SOXR Threads::Threads)
ha2g_add_fuzz(fuzz_words)
ha2g_add_fuzz(fuzz_npy TORCH)
ha2g_add_fuzz(fuzz_safetensors TORCH)
ha2g_add_fuzz(fuzz_pickle TORCH)
ha2g_add_fuzz(fuzz_zip TORCH)
ha2g_add_fuzz(fuzz_zip_file TORCH)
ha2g_add_fuzz(fuzz_config TORCH)
ha2g_add_fuzz(fuzz_model_meta TORCH)
ha2g_add_fuzz(fuzz_checkpoint TORCH MAX_LEN 262144)
ha2g_add_fuzz(fuzz_manifest TORCH)
ha2g_add_fuzz(fuzz_record TORCH MAX_LEN 262144)
ha2g_add_fuzz(fuzz_lmdb TORCH MAX_LEN 524288)
ha2g_add_fuzz(fuzz_serve_request SOURCES ${HA2G_SRC}/serve/request.cpp ${HA2G_FUZZ_AUDIO}
              LIBS PkgConfig::HTTPLIB PkgConfig::SOXR PkgConfig::SNDFILE Threads::Threads)
ha2g_add_fuzz(fuzz_bvh SOURCES ${HA2G_SRC}/motion/bvh.cpp ${HA2G_SRC}/motion/rotation.cpp)
ha2g_add_fuzz(fuzz_npz TORCH SOURCES ${HA2G_SRC}/io/npz.cpp ${HA2G_SRC}/io/zip_writer.cpp
              ${HA2G_SRC}/motion/smplx.cpp ${HA2G_SRC}/motion/smplx_tables.cpp ${HA2G_SRC}/motion/keypoints.cpp
              ${HA2G_SRC}/motion/rotation.cpp)
