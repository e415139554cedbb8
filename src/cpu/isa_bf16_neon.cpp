// isa_bf16_neon.cpp — the bf16 dot of the NEON backend (cpu/isa.h canonical
// arithmetic). AArch64's flush-to-zero mode judges tininess before rounding,
// not after as the rule does, so this kernel runs IEEE FMAs (FPCR.FZ off, as
// a Linux thread starts) only where they give the rule's bits, and the
// scalar rule elsewhere.
//
// Why IEEE FMAs are exact there: a normal bf16 with biased exponent e is a
// multiple of 2^(e - 134) (7 fraction bits), so the product of a nonzero
// activation and weight is a multiple of 2^(ex + ew - 268). If every such
// pair has ex + ew >= 143, every partial sum is a multiple of 2^-125, so it
// is 0 or at least 2^-125 in magnitude: no step of st() flushes, and st() is
// then the FMA's round to nearest even. Denormal bf16 inputs (which the rule
// reads as 0) send their 16-row group to the scalar rule. Same panels and
// activation words as every backend (kernels.h).
#include "cpu/isa.h"

#if MULTIACT_BUILD_NEON
#include <arm_neon.h>

#include "cpu/vec.h"

namespace multiact {
namespace isa {
namespace {

constexpr int N_MR = 4;            // activation rows per register tile (x 16 outputs: 16 accumulators)
constexpr int kZeroExp = 1000;     // a zero takes part in no product
constexpr int kDenormExp = -1000;  // a denormal input: this group takes the scalar rule

// The smallest biased exponent among the nonzero halves of n pair words.
int min_exponent(const uint32_t* w, int64_t n) {
    int lo = kZeroExp;
    for (int64_t i = 0; i < n; i++)
        for (int h = 0; h < 2; h++) {
            const uint32_t v = (w[i] >> (16 * h)) & 0x7fffu;
            const int e = (int)(v >> 7);
            const int eff = e != 0 ? e : (v != 0 ? kDenormExp : kZeroExp);
            lo = eff < lo ? eff : lo;
        }
    return lo;
}

MULTIACT_INLINE float32x4_t n_hi(uint32x4_t v) { return vreinterpretq_f32_u32(vandq_u32(v, vdupq_n_u32(0xffff0000u))); }
MULTIACT_INLINE float32x4_t n_lo(uint32x4_t v) { return vreinterpretq_f32_u32(vshlq_n_u32(v, 16)); }
MULTIACT_INLINE float bits_f32(uint32_t u) { return vgetq_lane_f32(vreinterpretq_f32_u32(vdupq_n_u32(u)), 0); }

// y[0:R, 0:nv] (nv <= 16) = rows x against one group w (16 words per pair), then + bias.
template <int R>
MULTIACT_INLINE void n_tile(int64_t pairs, const uint32_t* w, const uint32_t* x, int64_t xs, float* y, int64_t ldy,
                            int64_t nv, const float* bias) {
    float32x4_t acc[R][4];
    #pragma GCC unroll 8
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 4
        for (int j = 0; j < 4; j++) acc[r][j] = vdupq_n_f32(0.0f);
    for (int64_t p = 0; p < pairs; p++) {
        float32x4_t wh[4], wl[4];
        #pragma GCC unroll 4
        for (int j = 0; j < 4; j++) {
            const uint32x4_t wv = vld1q_u32(w + p * 16 + 4 * j);
            wh[j] = n_hi(wv);
            wl[j] = n_lo(wv);
        }
        #pragma GCC unroll 8
        for (int r = 0; r < R; r++) {
            const uint32_t xw = x[r * xs + p];
            const float xh = bits_f32(xw & 0xffff0000u), xl = bits_f32(xw << 16);
            #pragma GCC unroll 4
            for (int j = 0; j < 4; j++) acc[r][j] = vfmaq_n_f32(acc[r][j], wh[j], xh);  // the odd element first
            #pragma GCC unroll 4
            for (int j = 0; j < 4; j++) acc[r][j] = vfmaq_n_f32(acc[r][j], wl[j], xl);
        }
    }
    alignas(16) float tmp[16];
    for (int r = 0; r < R; r++) {
        #pragma GCC unroll 4
        for (int j = 0; j < 4; j++) vst1q_f32(tmp + 4 * j, acc[r][j]);
        for (int64_t j = 0; j < nv; j++) y[r * ldy + j] = bias ? tmp[j] + bias[j] : tmp[j];
    }
}

}  // namespace

void linear_bf16_neon(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                      int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    int xmin = kZeroExp;
    for (int64_t m = 0; m < M; m++) {
        const int e = min_exponent(xb + m * xs, pairs);
        xmin = e < xmin ? e : xmin;
    }
    for (int64_t n = n0; n < n1; n += 16) {
        const int64_t nv = n1 - n < 16 ? n1 - n : 16;
        const uint32_t* g = wp + (n / 16) * pairs * 16;
        const float* bn = bias ? bias + n : nullptr;
        if (xmin + min_exponent(g, pairs * 16) < 143) {
            linear_bf16_scalar(wp, pairs, bias, xb, xs, M, y, ldy, n, n + nv);
            continue;
        }
        int64_t m = 0;
        for (; m + N_MR <= M; m += N_MR) n_tile<N_MR>(pairs, g, xb + m * xs, xs, y + m * ldy + n, ldy, nv, bn);
        for (; m < M; m++) n_tile<1>(pairs, g, xb + m * xs, xs, y + m * ldy + n, ldy, nv, bn);
    }
}

}  // namespace isa
}  // namespace multiact
#endif
