# Training: losses, one training iteration, resumable training state, the trainer loops (no rendering),
# and data-parallel training on c10d (distributed.cpp) with its single-machine launcher (launcher.cpp).
ha2g_add_lib(ha2g_train SOURCES losses.cpp train_step.cpp checkpoint.cpp trainer.cpp
  train_seq2seq.cpp train_speech2gesture.cpp train_embed.cpp train_trimodal.cpp train_baseline.cpp trainer_common.cpp
  distributed.cpp launcher.cpp
  DEPS ha2g_eval ha2g_data ha2g_modelfile ha2g_text ha2g_baselines ha2g_model ha2g_io ha2g_skeleton ha2g_common)
# ProcessGroupGloo.hpp is behind USE_C10D_GLOO and includes gloo's headers: Debian's libtorch-dev has them
# in libgloo-dev (link -lgloo); a LibTorch that ships include/gloo has gloo inside libtorch_cpu.
target_compile_definitions(ha2g_train PRIVATE USE_C10D_GLOO)
if(EXISTS "${TORCH_INSTALL_PREFIX}/include/gloo")
  target_include_directories(ha2g_train PRIVATE "${TORCH_INSTALL_PREFIX}/include")
else()
  find_path(GLOO_INCLUDE_DIR gloo/config.h REQUIRED)
  find_library(GLOO_LIBRARY gloo REQUIRED)
  target_include_directories(ha2g_train PRIVATE ${GLOO_INCLUDE_DIR})
  target_link_libraries(ha2g_train PUBLIC ${GLOO_LIBRARY})
endif()
# NCCL for CUDA builds of LibTorch (ProcessGroupNCCL.hpp needs nccl.h: the CUDA toolkit's, or
# HA2G_NCCL_INCLUDE_DIR, e.g. the nvidia-nccl wheel's include folder).
set(HA2G_NCCL_INCLUDE_DIR "" CACHE PATH "folder with nccl.h (CUDA LibTorch builds)")
if(TORCH_CUDA_LIBRARIES)
  find_path(NCCL_INCLUDE_DIR nccl.h HINTS ${HA2G_NCCL_INCLUDE_DIR} ${CUDA_INCLUDE_DIRS} ${CUDAToolkit_INCLUDE_DIRS})
  if(NCCL_INCLUDE_DIR)
    set(HA2G_WITH_NCCL ON CACHE BOOL "NCCL process groups compiled in" FORCE)
    target_compile_definitions(ha2g_train PRIVATE USE_C10D_NCCL)
    target_include_directories(ha2g_train PRIVATE ${NCCL_INCLUDE_DIR})
  else()
    message(WARNING "CUDA LibTorch without nccl.h: distributed training on GPUs will use gloo (set HA2G_NCCL_INCLUDE_DIR)")
  endif()
endif()
if(NOT HA2G_WITH_NCCL)
  set(HA2G_WITH_NCCL OFF CACHE BOOL "NCCL process groups compiled in" FORCE)
endif()
