// isa_neon.cpp — the aarch64 NEON backend ("neon-dotprod" when compiled
// with the dot-product extension, e.g. -march=armv8.2-a+dotprod).
//
// f32/f16/bf16 GEMM: vec_gemm.h with 6 x 16 register tiles (4 vectors) and
// panels of 128 k; row kernels: vec_rows.h.
// Q8_0: per block an exact int32 dot (SDOT when available, else widening
// multiply-accumulate), then one scalar FMA per block.
// bf16 dot: isa_bf16_neon.cpp.
#include "cpu/isa.h"

#if MULTIACT_BUILD_NEON
#include <cmath>

#include "cpu/vec.h"
#include "cpu/vec_gemm.h"
#include "cpu/vec_rows.h"

namespace multiact {
namespace isa {
namespace {

MULTIACT_INLINE int32_t block_isum(const int8_t* a, const int8_t* b) {
#if defined(__ARM_FEATURE_DOTPROD)
    int32x4_t s = vdupq_n_s32(0);
    s = vdotq_s32(s, vld1q_s8(a), vld1q_s8(b));
    s = vdotq_s32(s, vld1q_s8(a + 16), vld1q_s8(b + 16));
    return vaddvq_s32(s);
#else
    int32x4_t s = vdupq_n_s32(0);
    #pragma GCC unroll 16
    for (int h = 0; h < 2; h++) {
        const int8x16_t x = vld1q_s8(a + 16 * h), w = vld1q_s8(b + 16 * h);
        s = vpadalq_s16(s, vmull_s8(vget_low_s8(x), vget_low_s8(w)));
        s = vpadalq_s16(s, vmull_high_s8(x, w));
    }
    return vaddvq_s32(s);
#endif
}

float dot_q8_0_neon(int64_t n, const block_q8_0* x, const block_q8_0* y) {
    float acc = 0.0f;
    for (int64_t b = 0; b < n / QK8_0; b++)
        acc = std::fma((float)block_isum(x[b].qs, y[b].qs), f16_to_f32(x[b].d) * f16_to_f32(y[b].d), acc);
    return acc;
}

void quantize_row_q8_0_neon(const float* x, block_q8_0* y, int64_t n) {
    for (int64_t b = 0; b < n / QK8_0; b++) {
        const float* xb = x + b * QK8_0;
        float32x4_t v[8];
        float32x4_t mx = vdupq_n_f32(0.0f);
        #pragma GCC unroll 16
        for (int i = 0; i < 8; i++) {
            v[i] = vld1q_f32(xb + 4 * i);
            mx = vmaxq_f32(mx, vabsq_f32(v[i]));
        }
        const float d = vmaxvq_f32(mx) / 127.0f;
        const float id = d != 0.0f ? 1.0f / d : 0.0f;
        y[b].d = f32_to_f16(d);
        int32x4_t q[8];
        #pragma GCC unroll 16
        for (int i = 0; i < 8; i++) q[i] = vcvtaq_s32_f32(vmulq_n_f32(v[i], id));  // ties away from zero, as lround
        #pragma GCC unroll 16
        for (int h = 0; h < 2; h++) {
            const int16x8_t lo = vcombine_s16(vmovn_s32(q[4 * h]), vmovn_s32(q[4 * h + 1]));
            const int16x8_t hi = vcombine_s16(vmovn_s32(q[4 * h + 2]), vmovn_s32(q[4 * h + 3]));
            vst1q_s8(y[b].qs + 16 * h, vcombine_s8(vmovn_s16(lo), vmovn_s16(hi)));
        }
    }
}

void q8_prepare_neon(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t, void* xq) {
    block_q8_0* q = static_cast<block_q8_0*>(xq);
    for (int64_t m = m0; m < m1; m++) quantize_row_q8_0_neon(x + m * ldx, q + m * (K / QK8_0), K);
}

void linear_q8_neon(const weight& W, const float* bias, const void* xqv, int64_t M, float* y, int64_t ldy,
                    int64_t n0, int64_t n1) {
    const int64_t nb = W.cols / QK8_0;
    const block_q8_0* xb = static_cast<const block_q8_0*>(xqv);
    const block_q8_0* wb = static_cast<const block_q8_0*>(W.data);
    for (int64_t m = 0; m < M; m++)
        for (int64_t n = n0; n < n1; n++) {
            const float acc = dot_q8_0_neon(W.cols, xb + m * nb, wb + n * nb);
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
}


using V = vec::neon;
using G = vec::gemm<V, 4, 6, 128>;

}  // namespace

const backend be_neon = {
#if defined(__ARM_FEATURE_DOTPROD)
    "neon-dotprod",
#else
    "neon",
#endif
    G::linear_fp,
    q8_x_bytes_scalar,
    q8_prepare_neon,
    linear_q8_neon,
    G::gemm_nt,
    G::gemm_nn,
    vec::dot_f32<V>,
    dot_q8_0_neon,
    quantize_row_q8_0_neon,
    vec::softmax_row<V>,
    vec::layer_norm_row<V>,
    vec::gelu_row<V>,
    vec::silu_row<V>,
    vec::gelu_backward_row<V>,
    vec::add_row<V>,
    vec::layer_norm_backward_row<V>,
    vec::conv_tile<V>,
    nullptr,
    nullptr,
    nullptr,
    bf16_prepare_scalar,
    linear_bf16_neon,
};

}  // namespace isa
}  // namespace multiact
#endif
