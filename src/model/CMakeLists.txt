# Model concern: configs and every HA2G network, one block per file (no file I/O besides reading YAML configs).
ha2g_add_lib(ha2g_model SOURCES
  config.cpp
  model_size.cpp
  gru.cpp
  gru_kernels.cpp
  gru_kernels_portable.cpp
  audio_encoder.cpp
  text_encoder.cpp
  generator.cpp
  discriminator.cpp
  pose_conv.cpp
  motion_ae.cpp
  ha2g_model.cpp
  forward.cpp
  weights.cpp
  batch_norm.cpp
  DEPS ha2g_skeleton ha2g_common yaml-cpp)

# The fast GRU kernels: one source (gru_kernels_impl.h) built per instruction set, chosen at run time
# (gru_kernels.cpp). These files include no torch header, so they skip the precompiled header (whose
# flags differ). fp-contract lets the vector multiply-adds become FMAs.
set(ha2g_kernel_flags -O3 -ffp-contract=fast)
set_source_files_properties(gru_kernels.cpp gru_kernels_portable.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
  COMPILE_OPTIONS "${ha2g_kernel_flags}")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(ha2g_model PRIVATE gru_kernels_avx2.cpp gru_kernels_avx512.cpp)
  set_source_files_properties(gru_kernels_avx2.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
    COMPILE_OPTIONS "${ha2g_kernel_flags};-mavx2;-mfma")
  set_source_files_properties(gru_kernels_avx512.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
    COMPILE_OPTIONS "${ha2g_kernel_flags};-mavx512f;-mavx2;-mfma")
  set_source_files_properties(gru_kernels.cpp PROPERTIES COMPILE_DEFINITIONS HA2G_KERNELS_X86=1)
endif()

# gru.cpp runs the two directions of a layer on two threads with at::parallel_for. With LibTorch's OpenMP
# backend that is a header template whose `#pragma omp parallel` only takes effect in a file compiled with
# OpenMP; without it the directions ran one after the other (measured: 9.4 ms for 1 and 9.2 ms for 2
# threads). The pool is LibTorch's own (GCC's libgomp), so only with GCC; other compilers keep the serial
# loop. Built without the precompiled header, whose flags differ.
find_package(OpenMP COMPONENTS CXX)
if(OpenMP_CXX_FOUND AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(gru.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON COMPILE_OPTIONS "${OpenMP_CXX_FLAGS}")
  target_link_libraries(ha2g_model PRIVATE ${OpenMP_CXX_LIBRARIES})  # the library only: the flag is for gru.cpp alone
endif()
