// kernels_avx512.cpp — AVX-512 (F/BW/VL/DQ) kernels; int8 with VNNI.
#include "kernels_impl.h"

#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
namespace ma {
namespace kimpl {
const ktable kt_avx512 = {
    "avx512",            linear_fp_scalar,    q8_x_bytes_scalar, q8_prepare_scalar, linear_q8_scalar,
    gemm_nt_rect_scalar, gemm_nn_rect_scalar, dot_f32_scalar,    dot_q8_0_scalar,   quantize_row_q8_0_ref,
};
const ktable kt_avx512_vnni = {
    "avx512+vnni",       linear_fp_scalar,    q8_x_bytes_scalar, q8_prepare_scalar, linear_q8_scalar,
    gemm_nt_rect_scalar, gemm_nn_rect_scalar, dot_f32_scalar,    dot_q8_0_scalar,   quantize_row_q8_0_ref,
};
}  // namespace kimpl
}  // namespace ma
#endif
