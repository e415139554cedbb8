// kernels_neon.cpp — NEON kernels for aarch64.
#include "kernels_impl.h"

#if defined(__aarch64__) && defined(__ARM_NEON)
namespace ma {
namespace kimpl {
const ktable kt_neon = {
    "neon",              linear_fp_scalar,    q8_x_bytes_scalar, q8_prepare_scalar, linear_q8_scalar,
    gemm_nt_rect_scalar, gemm_nn_rect_scalar, dot_f32_scalar,    dot_q8_0_scalar,   quantize_row_q8_0_ref,
};
}  // namespace kimpl
}  // namespace ma
#endif
