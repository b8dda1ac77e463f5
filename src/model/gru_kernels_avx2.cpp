// The fast GRU kernels built for avx2 (see gru_kernels_impl.h; compile flags in model/CMakeLists.txt).
#define HA2G_KERNEL_NS avx2
#define HA2G_KERNEL_VL 8
#define HA2G_KERNEL_NAME "avx2"
#include "model/gru_kernels_impl.h"
