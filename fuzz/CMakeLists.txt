# Fuzz targets for the parsers of outside files (enable with -DHA2G_BUILD_FUZZ=ON).
# With clang (-DCMAKE_CXX_COMPILER=clang++) each target is a libFuzzer binary with ASan + UBSan; with
# other compilers it links driver.cpp, a small replay + mutation loop, so CTest can still run it.
# Adding a target is one line:  ha2g_add_fuzz(<name> [TORCH] [SOURCES sources to instrument...] [LIBS libraries...])
# (TORCH: links LibTorch and compiles as C++17 — LibTorch 1.13's headers do not build with clang in C++20).
# (<name>.cpp defines LLVMFuzzerTestOneInput and, optionally, seeds through fuzz/seeds.h).
# CTest runs each target twice: <name>_seeds writes its generated seed corpus, <name>_run fuzzes it for
# HA2G_FUZZ_RUNS iterations.
enable_testing()
set(HA2G_FUZZ_RUNS 3000 CACHE STRING "Iterations per fuzz target in the CTest run")
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(HA2G_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
  set(HA2G_FUZZ_LIBFUZZER ON)
else()
  set(HA2G_FUZZ_FLAGS "")
  set(HA2G_FUZZ_LIBFUZZER OFF)
  message(STATUS "fuzz: ${CMAKE_CXX_COMPILER_ID} has no libFuzzer; building replay drivers (use clang++ to fuzz)")
endif()
set(HA2G_SRC ${CMAKE_SOURCE_DIR}/src)

# `cmake --build <dir> --target fuzzers` builds every fuzz target and nothing else.
add_custom_target(fuzzers)

function(ha2g_add_fuzz name)
  cmake_parse_arguments(A "TORCH" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp ${A_SOURCES})
  add_dependencies(fuzzers ${name})
  # Self-contained on purpose: the sources under test are compiled into the target (so they are
  # instrumented) and the project's torch PCH is not used (clang cannot build it with its flags).
  target_link_libraries(${name} PRIVATE ${A_LIBS})
  if(A_TORCH)
    target_link_libraries(${name} PRIVATE ${TORCH_LIBRARIES})
    if(HA2G_FUZZ_LIBFUZZER)
      set_target_properties(${name} PROPERTIES CXX_STANDARD 17)
    endif()
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
  if(HA2G_FUZZ_LIBFUZZER)
    target_compile_options(${name} PRIVATE ${HA2G_FUZZ_FLAGS})
    target_link_options(${name} PRIVATE ${HA2G_FUZZ_FLAGS})
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/driver.cpp)
  endif()
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${corpus})
  add_test(NAME ${name}_seeds
           COMMAND ${CMAKE_COMMAND} -E env HA2G_FUZZ_WRITE_SEEDS=${corpus} $<TARGET_FILE:${name}> -runs=0)
  set_tests_properties(${name}_seeds PROPERTIES FIXTURES_SETUP ${name}_corpus)
  add_test(NAME ${name}_run
           COMMAND ${name} -runs=${HA2G_FUZZ_RUNS} -seed=1 -max_len=65536 -max_total_time=120 -rss_limit_mb=4096 ${corpus})
  set_tests_properties(${name}_run PROPERTIES FIXTURES_REQUIRED ${name}_corpus TIMEOUT 300)
endfunction()

set(HA2G_FUZZ_COMMON ${HA2G_SRC}/common/error.cpp ${HA2G_SRC}/common/atomic_file.cpp)

set(HA2G_FUZZ_AUDIO ${HA2G_SRC}/audio/wav.cpp ${HA2G_SRC}/audio/stream.cpp ${HA2G_SRC}/audio/resample.cpp)
ha2g_add_fuzz(fuzz_wav SOURCES ${HA2G_FUZZ_AUDIO} ${HA2G_FUZZ_COMMON} LIBS PkgConfig::SNDFILE PkgConfig::SOXR Threads::Threads)
ha2g_add_fuzz(fuzz_media SOURCES ${HA2G_SRC}/media/container.cpp ${HA2G_SRC}/media/audio_input.cpp
              ${HA2G_SRC}/media/video_input.cpp ${HA2G_FUZZ_AUDIO} ${HA2G_FUZZ_COMMON}
              LIBS PkgConfig::FFMPEG PkgConfig::SNDFILE PkgConfig::SOXR Threads::Threads nlohmann_json::nlohmann_json)
ha2g_add_fuzz(fuzz_words SOURCES ${HA2G_SRC}/text/words.cpp ${HA2G_SRC}/text/words_write.cpp ${HA2G_FUZZ_COMMON} LIBS nlohmann_json::nlohmann_json)
ha2g_add_fuzz(fuzz_npy TORCH SOURCES ${HA2G_SRC}/io/npy.cpp ${HA2G_FUZZ_COMMON} LIBS nlohmann_json::nlohmann_json)
ha2g_add_fuzz(fuzz_safetensors TORCH SOURCES ${HA2G_SRC}/io/safetensors.cpp ${HA2G_FUZZ_COMMON}
              LIBS nlohmann_json::nlohmann_json)
ha2g_add_fuzz(fuzz_pickle TORCH SOURCES ${HA2G_SRC}/io/pickle.cpp ${HA2G_SRC}/io/zip_reader.cpp ${HA2G_FUZZ_COMMON}
              LIBS PkgConfig::LIBZIP nlohmann_json::nlohmann_json)
ha2g_add_fuzz(fuzz_zip TORCH SOURCES ${HA2G_SRC}/io/pickle.cpp ${HA2G_SRC}/io/zip_reader.cpp ${HA2G_SRC}/io/zip_writer.cpp ${HA2G_FUZZ_COMMON}
              LIBS PkgConfig::LIBZIP nlohmann_json::nlohmann_json)
ha2g_add_fuzz(fuzz_serve_request SOURCES ${HA2G_SRC}/serve/request.cpp ${HA2G_FUZZ_AUDIO} ${HA2G_FUZZ_COMMON}
              LIBS PkgConfig::HTTPLIB PkgConfig::SOXR PkgConfig::SNDFILE nlohmann_json::nlohmann_json Threads::Threads)
ha2g_add_fuzz(fuzz_bvh SOURCES ${HA2G_SRC}/motion/bvh.cpp ${HA2G_SRC}/motion/rotation.cpp ${HA2G_FUZZ_COMMON})
ha2g_add_fuzz(fuzz_npz TORCH SOURCES ${HA2G_SRC}/io/npz.cpp ${HA2G_SRC}/io/npy.cpp ${HA2G_SRC}/io/zip_reader.cpp ${HA2G_SRC}/io/zip_writer.cpp
              ${HA2G_SRC}/motion/smplx.cpp ${HA2G_SRC}/motion/smplx_tables.cpp ${HA2G_SRC}/motion/keypoints.cpp
              ${HA2G_SRC}/motion/rotation.cpp ${HA2G_SRC}/skeleton/skeleton.cpp ${HA2G_SRC}/skeleton/tables.cpp
              ${HA2G_FUZZ_COMMON} LIBS PkgConfig::LIBZIP nlohmann_json::nlohmann_json)
