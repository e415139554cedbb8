// isa_bf16_avx2.cpp — the bf16 dot of the AVX2 backend (cpu/isa.h canonical
// arithmetic) with f32 FMAs under MXCSR FTZ|DAZ, which give VDPBF16PS's bits:
// per output lane the odd element's product first, then the even one's.
// Same panels and activation words as every backend (kernels.h).
#include "cpu/isa.h"

#if MULTIACT_BUILD_AVX2
#include <immintrin.h>

#include "cpu/vec.h"

namespace multiact {
namespace isa {
namespace {

constexpr int B2_MR = 4;        // activation rows per register tile (x 16 outputs: 8 accumulators)
constexpr int64_t B2_KC = 256;  // k pairs per chunk (one group: 16 KiB)

MULTIACT_INLINE __m256 b2_hi(__m256i v) { return _mm256_castsi256_ps(_mm256_and_si256(v, _mm256_set1_epi32((int)0xffff0000u))); }
MULTIACT_INLINE __m256 b2_lo(__m256i v) { return _mm256_castsi256_ps(_mm256_slli_epi32(v, 16)); }

// y[0:R, 0:nv] (nv <= 16) (+)= pairs [0, np) of rows x against one group w (16 words per pair).
template <int R>
MULTIACT_INLINE void b2_tile(int64_t np, const uint32_t* w, const uint32_t* x, int64_t xs, float* y, int64_t ldy,
                             int64_t nv, bool first, bool last, const float* bias) {
    __m256 acc[R][2];
    alignas(32) float tmp[16];
    for (int r = 0; r < R; r++) {
        if (first) {
            acc[r][0] = acc[r][1] = _mm256_setzero_ps();
        } else {
            for (int j = 0; j < 16; j++) tmp[j] = j < nv ? y[r * ldy + j] : 0.0f;
            acc[r][0] = _mm256_load_ps(tmp);
            acc[r][1] = _mm256_load_ps(tmp + 8);
        }
    }
    for (int64_t p = 0; p < np; p++) {
        const __m256i w0 = _mm256_load_si256(reinterpret_cast<const __m256i*>(w + p * 16));
        const __m256i w1 = _mm256_load_si256(reinterpret_cast<const __m256i*>(w + p * 16 + 8));
        const __m256 h0 = b2_hi(w0), h1 = b2_hi(w1), l0 = b2_lo(w0), l1 = b2_lo(w1);
        #pragma GCC unroll 8
        for (int r = 0; r < R; r++) {
            const __m256i xv = _mm256_set1_epi32((int)x[r * xs + p]);
            const __m256 xh = b2_hi(xv), xl = b2_lo(xv);
            acc[r][0] = _mm256_fmadd_ps(xh, h0, acc[r][0]);
            acc[r][1] = _mm256_fmadd_ps(xh, h1, acc[r][1]);
            acc[r][0] = _mm256_fmadd_ps(xl, l0, acc[r][0]);
            acc[r][1] = _mm256_fmadd_ps(xl, l1, acc[r][1]);
        }
    }
    for (int r = 0; r < R; r++) {
        _mm256_store_ps(tmp, acc[r][0]);
        _mm256_store_ps(tmp + 8, acc[r][1]);
        for (int j = 0; j < nv; j++) y[r * ldy + j] = last && bias ? tmp[j] + bias[j] : tmp[j];
    }
}

void b2_gemm(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs, int64_t M, float* y,
             int64_t ldy, int64_t n0, int64_t n1) {
    for (int64_t n = n0; n < n1; n += 16) {
        const int64_t nv = n1 - n < 16 ? n1 - n : 16;
        const uint32_t* g = wp + (n / 16) * pairs * 16;
        const float* bn = bias ? bias + n : nullptr;
        for (int64_t p0 = 0; p0 < pairs || p0 == 0; p0 += B2_KC) {
            const int64_t np = pairs - p0 < B2_KC ? pairs - p0 : B2_KC;
            const bool first = p0 == 0, last = p0 + B2_KC >= pairs;
            int64_t m = 0;
            for (; m + B2_MR <= M; m += B2_MR)
                b2_tile<B2_MR>(np, g + p0 * 16, xb + m * xs + p0, xs, y + m * ldy + n, ldy, nv, first, last, bn);
            for (; m < M; m++) b2_tile<1>(np, g + p0 * 16, xb + m * xs + p0, xs, y + m * ldy + n, ldy, nv, first, last, bn);
            if (last) break;
        }
    }
}

}  // namespace

void linear_bf16_fma256(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    // b2_gemm is a call: no FMA can move across the MXCSR writes.
    const unsigned csr = _mm_getcsr();
    _mm_setcsr(csr | 0x8040u);  // FTZ | DAZ
    b2_gemm(wp, pairs, bias, xb, xs, M, y, ldy, n0, n1);
    _mm_setcsr(csr);
}

}  // namespace isa
}  // namespace multiact
#endif
