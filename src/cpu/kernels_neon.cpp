// kernels_neon.cpp — NEON kernels for aarch64.
//
// f32/f16/bf16 linear: W panels of 16 rows x 128 k are transposed (widened to
// f32) into a stack buffer; a 6 x 16 register tile runs FMLA-by-scalar over k
// (one FMA chain per output, in k order, as in kernels_impl.h). Column tails
// of gemm_nn use the scalar rectangle, which follows the same rule.
// Q8_0: per block an exact int32 dot (SDOT when available, else widening
// multiply-accumulate), then one scalar FMA per block.
#include "cpu/kernels_impl.h"

#if defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>

#include <cmath>

#define MULTIACT_INLINE inline __attribute__((always_inline))

namespace multiact {
namespace kimpl {
namespace {

constexpr int NR = 16;
constexpr int MR = 6;
constexpr int KC = 128;

template <type T> MULTIACT_INLINE float load1(const uint8_t* row, int64_t k) {
    if (T == TYPE_F32) return reinterpret_cast<const float*>(row)[k];
    const uint16_t h = reinterpret_cast<const uint16_t*>(row)[k];
    return T == TYPE_F16 ? f16_to_f32(h) : bf16_to_f32(h);
}

template <type T>
void pack_panel(const uint8_t* W, int64_t row_stride, int64_t n, int64_t nv, int64_t k0, int64_t kc, float* buf) {
    for (int64_t j = 0; j < NR; j++) {
        if (j < nv) {
            const uint8_t* row = W + (n + j) * row_stride;
            for (int64_t k = 0; k < kc; k++) buf[k * NR + j] = load1<T>(row, k0 + k);
        } else {
            for (int64_t k = 0; k < kc; k++) buf[k * NR + j] = 0.0f;
        }
    }
}

enum epi_kind { EPI_NONE, EPI_BIAS, EPI_ALPHA, EPI_ACCUM };
struct epilogue {
    epi_kind kind;
    const float* bias;
    float alpha;
};

// c[0:R, 0:nv] (+)= a[0:R, 0:kc] * b[0:kc, 0:16] (b has 16 readable columns).
template <int R>
MULTIACT_INLINE void tile(int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                    int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    float32x4_t acc[R][4];
    float tmp[NR];
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++) {
        if (!first) {
            for (int j = 0; j < NR; j++) tmp[j] = j < nv ? c[r * ldc + j] : 0.0f;
        }
        #pragma GCC unroll 16
        for (int j = 0; j < 4; j++) acc[r][j] = first ? vdupq_n_f32(0.0f) : vld1q_f32(tmp + 4 * j);
    }
    for (int64_t k = 0; k < kc; k++) {
        float32x4_t bv[4];
        #pragma GCC unroll 16
        for (int j = 0; j < 4; j++) bv[j] = vld1q_f32(b + k * ldb + 4 * j);
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            const float av = a[r * lda + k];
            #pragma GCC unroll 16
            for (int j = 0; j < 4; j++) acc[r][j] = vfmaq_n_f32(acc[r][j], bv[j], av);
        }
    }
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++) {
        #pragma GCC unroll 16
        for (int j = 0; j < 4; j++) vst1q_f32(tmp + 4 * j, acc[r][j]);
        for (int j = 0; j < nv && j < NR; j++) {
            float v = tmp[j];
            if (last) {
                if (ep.kind == EPI_BIAS) v = v + ep.bias[col0 + j];
                else if (ep.kind == EPI_ALPHA) v = ep.alpha * v;
                else if (ep.kind == EPI_ACCUM) v = c[r * ldc + j] + v;
            }
            c[r * ldc + j] = v;
        }
    }
}

void tile_rows(int64_t rows, int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
               int64_t ldc, int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    int64_t m = 0;
    for (; m + MR <= rows; m += MR) tile<MR>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0);
    switch (rows - m) {
        case 1: tile<1>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 2: tile<2>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 3: tile<3>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 4: tile<4>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 5: tile<5>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        default: break;
    }
}

template <type T>
void panel_gemm(const uint8_t* W, int64_t row_stride, int64_t K, const float* x, int64_t ldx, int64_t M, float* y,
                int64_t ldy, int64_t n0, int64_t n1, const epilogue& ep) {
    alignas(16) float buf[KC * NR];
    for (int64_t n = n0; n < n1; n += NR) {
        const int64_t nv = n1 - n < NR ? n1 - n : NR;
        for (int64_t k0 = 0;; k0 += KC) {
            const int64_t kc = K - k0 < KC ? K - k0 : KC;
            pack_panel<T>(W, row_stride, n, nv, k0, kc, buf);
            const bool last = k0 + kc >= K;
            tile_rows(M, kc, x + k0, ldx, buf, NR, y + n, ldy, nv, k0 == 0, last, ep, n);
            if (last) break;
        }
    }
}

void linear_fp_neon(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                    int64_t ldy, int64_t n0, int64_t n1) {
    const epilogue ep = {bias ? EPI_BIAS : EPI_NONE, bias, 1.0f};
    const uint8_t* w = static_cast<const uint8_t*>(W.data);
    const int64_t rs = row_bytes(W.typ, W.cols);
    switch (W.typ) {
        case TYPE_F16: panel_gemm<TYPE_F16>(w, rs, W.cols, x, ldx, M, y, ldy, n0, n1, ep); break;
        case TYPE_BF16: panel_gemm<TYPE_BF16>(w, rs, W.cols, x, ldx, M, y, ldy, n0, n1, ep); break;
        default: panel_gemm<TYPE_F32>(w, rs, W.cols, x, ldx, M, y, ldy, n0, n1, ep); break;
    }
}

void gemm_nt_neon(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                  int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc) {
    const epilogue ep = {EPI_ALPHA, nullptr, alpha};
    panel_gemm<TYPE_F32>(reinterpret_cast<const uint8_t*>(B), ldb * 4, K, A + m0 * lda, lda, m1 - m0,
                         C + m0 * ldc, ldc, n0, n1, ep);
}

void gemm_nn_neon(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
                  const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    const epilogue ep = {accumulate ? EPI_ACCUM : EPI_NONE, nullptr, 1.0f};
    int64_t n = n0;
    for (; n + NR <= n1; n += NR)
        tile_rows(m1 - m0, K, A + m0 * lda, lda, B + n, ldb, C + m0 * ldc + n, ldc, NR, true, true, ep, n);
    if (n < n1) gemm_nn_rect_scalar(m0, m1, n, n1, K, A, lda, B, ldb, C, ldc, accumulate);
}

float dot_f32_neon(int64_t n, const float* x, const float* y) {
    float32x4_t a0 = vdupq_n_f32(0.0f), a1 = vdupq_n_f32(0.0f);
    int64_t i = 0;
    for (; i + 8 <= n; i += 8) {
        a0 = vfmaq_f32(a0, vld1q_f32(x + i), vld1q_f32(y + i));
        a1 = vfmaq_f32(a1, vld1q_f32(x + i + 4), vld1q_f32(y + i + 4));
    }
    float acc = vaddvq_f32(vaddq_f32(a0, a1));
    for (; i < n; i++) acc = std::fma(x[i], y[i], acc);
    return acc;
}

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

}  // namespace

const ktable kt_neon = {
    "neon",       linear_fp_neon, q8_x_bytes_scalar, q8_prepare_neon, linear_q8_neon,
    gemm_nt_neon, gemm_nn_neon,   dot_f32_neon,      dot_q8_0_neon,   quantize_row_q8_0_neon,
};

}  // namespace kimpl
}  // namespace multiact
#endif
