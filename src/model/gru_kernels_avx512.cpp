// The fast GRU kernels built for avx512 (see gru_kernels_impl.h; compile flags in model/CMakeLists.txt).
#define HA2G_KERNEL_NS avx512
#define HA2G_KERNEL_VL 16
#define HA2G_KERNEL_NAME "avx512"
#include "model/gru_kernels_impl.h"
