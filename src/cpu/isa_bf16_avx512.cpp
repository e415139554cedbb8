// isa_bf16_avx512.cpp — the bf16 dot of the AVX-512 backends (cpu/isa.h
// canonical arithmetic): activations rounded to bf16 pairs, and the GEMM over
// the 16-row panels of kernels.h, with VDPBF16PS (avx512-bf16, through a
// function-level target so a dispatch build needs no global flag) or with
// f32 FMAs under MXCSR FTZ|DAZ (avx512, avx512-vnni), which give the same bits.
#include "cpu/isa.h"

#if MULTIACT_BUILD_AVX512
#include <immintrin.h>

#include "cpu/vec.h"

namespace multiact {
namespace isa {
namespace {

#define MULTIACT_BF16 __attribute__((target("avx512bf16")))

constexpr int BF_NV = 4;        // groups of 16 outputs per register tile
constexpr int BF_MR = 6;        // activation rows per register tile
constexpr int64_t BF_KC = 128;  // k pairs per panel chunk (4 groups: 32 KiB)

MULTIACT_INLINE __mmask16 bf_mask(int64_t n) {
    return n >= 16 ? (__mmask16)0xffff : n <= 0 ? (__mmask16)0 : (__mmask16)((1u << n) - 1);
}

// One tile: y[0:R, 0:nv] (+)= over pairs [0, np) of rows x (xs words apart) and
// the groups pw[v] (16 words per pair). first: start at 0, else from y; last: + bias.
#define MULTIACT_BF16_TILE(NAME, ATTR, STEP)                                                                    \
    template <int R>                                                                                          \
    ATTR MULTIACT_INLINE void NAME(int64_t np, const uint32_t* const* pw, const uint32_t* x, int64_t xs, float* y, \
                                   int64_t ldy, int64_t nv, bool first, bool last, const float* bias) {        \
        __mmask16 cm[BF_NV];                                                                                   \
        _Pragma("GCC unroll 16") for (int v = 0; v < BF_NV; v++) cm[v] = bf_mask(nv - 16 * v);                 \
        __m512 acc[R][BF_NV];                                                                                  \
        _Pragma("GCC unroll 16") for (int r = 0; r < R; r++)                                                   \
            _Pragma("GCC unroll 16") for (int v = 0; v < BF_NV; v++)                                           \
                acc[r][v] = first ? _mm512_setzero_ps() : _mm512_maskz_loadu_ps(cm[v], y + r * ldy + 16 * v);  \
        for (int64_t p = 0; p < np; p++) {                                                                     \
            __m512i w[BF_NV];                                                                                  \
            _Pragma("GCC unroll 16") for (int v = 0; v < BF_NV; v++)                                           \
                w[v] = _mm512_load_si512(reinterpret_cast<const __m512i*>(pw[v] + p * 16));                   \
            _Pragma("GCC unroll 16") for (int r = 0; r < R; r++) {                                             \
                const __m512i xv = _mm512_set1_epi32((int)x[r * xs + p]);                                      \
                _Pragma("GCC unroll 16") for (int v = 0; v < BF_NV; v++) STEP(acc[r][v], xv, w[v]);           \
            }                                                                                                  \
        }                                                                                                      \
        _Pragma("GCC unroll 16") for (int v = 0; v < BF_NV; v++) {                                             \
            const __m512 bv = last && bias ? _mm512_maskz_loadu_ps(cm[v], bias + 16 * v) : _mm512_setzero_ps(); \
            _Pragma("GCC unroll 16") for (int r = 0; r < R; r++) {                                             \
                if (last && bias) acc[r][v] = _mm512_add_ps(acc[r][v], bv);                                    \
                _mm512_mask_storeu_ps(y + r * ldy + 16 * v, cm[v], acc[r][v]);                                \
            }                                                                                                  \
        }                                                                                                      \
    }

#define MULTIACT_STEP_DPBF16(a, xv, wv) (a) = _mm512_dpbf16_ps((a), (__m512bh)(xv), (__m512bh)(wv))
// Odd element (high half) first, then even: the order VDPBF16PS adds them.
#define MULTIACT_STEP_FMA(a, xv, wv)                                                                        \
    do {                                                                                                     \
        const __m512i hi_ = _mm512_set1_epi32((int)0xffff0000u);                                            \
        (a) = _mm512_fmadd_ps(_mm512_castsi512_ps(_mm512_and_si512((xv), hi_)),                              \
                              _mm512_castsi512_ps(_mm512_and_si512((wv), hi_)), (a));                        \
        (a) = _mm512_fmadd_ps(_mm512_castsi512_ps(_mm512_maskz_slli_epi32((__mmask16)0xffff, (xv), 16)),                              \
                              _mm512_castsi512_ps(_mm512_maskz_slli_epi32((__mmask16)0xffff, (wv), 16)), (a));                        \
    } while (0)

MULTIACT_BF16_TILE(bf_tile_dp, MULTIACT_BF16, MULTIACT_STEP_DPBF16)
MULTIACT_BF16_TILE(bf_tile_fma, , MULTIACT_STEP_FMA)

// Rows [0, M) in tiles of BF_MR, then one tile of the remaining rows.
#define MULTIACT_BF16_ROWS(NAME, ATTR, TILE)                                                                    \
    ATTR void NAME(int64_t np, const uint32_t* const* pw, const uint32_t* x, int64_t xs, int64_t M, float* y,   \
                   int64_t ldy, int64_t nv, bool first, bool last, const float* bias) {                         \
        int64_t m = 0;                                                                                         \
        for (; m + BF_MR <= M; m += BF_MR)                                                                     \
            TILE<BF_MR>(np, pw, x + m * xs, xs, y + m * ldy, ldy, nv, first, last, bias);                      \
        switch (M - m) {                                                                                       \
            case 5: TILE<5>(np, pw, x + m * xs, xs, y + m * ldy, ldy, nv, first, last, bias); break;           \
            case 4: TILE<4>(np, pw, x + m * xs, xs, y + m * ldy, ldy, nv, first, last, bias); break;           \
            case 3: TILE<3>(np, pw, x + m * xs, xs, y + m * ldy, ldy, nv, first, last, bias); break;           \
            case 2: TILE<2>(np, pw, x + m * xs, xs, y + m * ldy, ldy, nv, first, last, bias); break;           \
            case 1: TILE<1>(np, pw, x + m * xs, xs, y + m * ldy, ldy, nv, first, last, bias); break;           \
            default: break;                                                                                    \
        }                                                                                                      \
    }

static_assert(BF_MR == 6, "MULTIACT_BF16_ROWS handles tails of up to 5 rows");
MULTIACT_BF16_ROWS(bf_rows_dp, MULTIACT_BF16, bf_tile_dp)
MULTIACT_BF16_ROWS(bf_rows_fma, , bf_tile_fma)

using rows_fn = void (*)(int64_t, const uint32_t* const*, const uint32_t*, int64_t, int64_t, float*, int64_t, int64_t,
                         bool, bool, const float*);

// Panels of BF_NV groups, k in chunks of BF_KC pairs; partial sums pass through
// y exactly, so every output keeps one chain over its pairs in order.
void bf_gemm(rows_fn rows, const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
             int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    for (int64_t n = n0; n < n1; n += 16 * BF_NV) {
        const int64_t nv = n1 - n < 16 * BF_NV ? n1 - n : 16 * BF_NV;
        for (int64_t p0 = 0; p0 < pairs || p0 == 0; p0 += BF_KC) {
            const int64_t np = pairs - p0 < BF_KC ? pairs - p0 : BF_KC;
            const uint32_t* pw[BF_NV];
            for (int v = 0; v < BF_NV; v++) {
                const int64_t g = n / 16 + (nv > 16 * v ? v : 0);  // a missing group reads group n / 16 (masked)
                pw[v] = wp + (g * pairs + p0) * 16;
            }
            const bool last = p0 + BF_KC >= pairs;
            rows(np, pw, xb + p0, xs, M, y + n, ldy, nv, p0 == 0, last, bias ? bias + n : nullptr);
            if (last) break;
        }
    }
}

// bf(x) (VCVTNEPS2BF16's rule) with integer AVX-512F, 16 pairs at a time.
MULTIACT_INLINE __m512i bf_srl16(__m512i u) { return _mm512_maskz_srli_epi32((__mmask16)0xffff, u, 16); }
// Returns the bf16 bits in the low half of each 32-bit lane.
MULTIACT_INLINE __m512i bf_round16(__m512 v) {
    const __m512i u = _mm512_castps_si512(v);
    const __m512i ab = _mm512_and_si512(u, _mm512_set1_epi32(0x7fffffff));
    const __mmask16 den = _mm512_testn_epi32_mask(u, _mm512_set1_epi32(0x7f800000));
    const __mmask16 nan = _mm512_cmpgt_epu32_mask(ab, _mm512_set1_epi32(0x7f800000));
    const __m512i lsb = _mm512_and_si512(bf_srl16(u), _mm512_set1_epi32(1));
    __m512i r = bf_srl16(_mm512_add_epi32(u, _mm512_add_epi32(lsb, _mm512_set1_epi32(0x7fff))));
    r = _mm512_mask_mov_epi32(r, nan, _mm512_or_si512(bf_srl16(u), _mm512_set1_epi32(0x40)));
    r = _mm512_mask_mov_epi32(r, den, _mm512_and_si512(bf_srl16(u), _mm512_set1_epi32(0x8000)));
    return r;
}

}  // namespace

void linear_bf16_dpbf16(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    bf_gemm(bf_rows_dp, wp, pairs, bias, xb, xs, M, y, ldy, n0, n1);
}

void linear_bf16_fma512(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    // The rows function is a call: no FMA can move across the MXCSR writes.
    const unsigned csr = _mm_getcsr();
    _mm_setcsr(csr | 0x8040u);  // FTZ | DAZ
    bf_gemm(bf_rows_fma, wp, pairs, bias, xb, xs, M, y, ldy, n0, n1);
    _mm_setcsr(csr);
}

void bf16_prepare_avx512(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, uint32_t* xb, int64_t xs) {
    for (int64_t m = m0; m < m1; m++) {
        const float* xm = x + m * ldx;
        uint32_t* o = xb + m * xs;
        int64_t k = 0;
        const __m512i even16 = _mm512_set_epi16(62, 60, 58, 56, 54, 52, 50, 48, 46, 44, 42, 40, 38, 36, 34, 32, 30, 28, 26,
                                                24, 22, 20, 18, 16, 14, 12, 10, 8, 6, 4, 2, 0);
        for (; k + 32 <= K; k += 32) {
            const __m512i lo = bf_round16(_mm512_loadu_ps(xm + k)), hi = bf_round16(_mm512_loadu_ps(xm + k + 16));
            _mm512_storeu_si512(reinterpret_cast<__m512i*>(o + k / 2), _mm512_permutex2var_epi16(lo, even16, hi));
        }
        if (k < K) bf16_prepare_scalar(xm + k, ldx, K - k, 0, 1, o + k / 2, xs);
    }
}

}  // namespace isa
}  // namespace multiact
#endif
