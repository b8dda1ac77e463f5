// The fast GRU kernels built for portable (see gru_kernels_impl.h; compile flags in model/CMakeLists.txt).
#define HA2G_KERNEL_NS portable
#define HA2G_KERNEL_VL 4
#define HA2G_KERNEL_NAME "portable"
#include "model/gru_kernels_impl.h"
