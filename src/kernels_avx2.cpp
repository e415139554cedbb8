// kernels_avx2.cpp — AVX2 + FMA + F16C kernels.
#include "kernels_impl.h"

#if defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
namespace ma {
namespace kimpl {
const ktable kt_avx2 = {
    "avx2+fma",          linear_fp_scalar,    q8_x_bytes_scalar, q8_prepare_scalar, linear_q8_scalar,
    gemm_nt_rect_scalar, gemm_nn_rect_scalar, dot_f32_scalar,    dot_q8_0_scalar,   quantize_row_q8_0_ref,
};
}  // namespace kimpl
}  // namespace ma
#endif
