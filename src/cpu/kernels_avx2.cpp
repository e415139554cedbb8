// kernels_avx2.cpp — AVX2 + FMA + F16C kernels.
//
// f32/f16/bf16 linear: W panels of 16 rows x 256 k are transposed (and widened
// to f32) into a stack buffer; a 6 x 16 register tile runs a broadcast-FMA
// loop over k (one FMA chain per output, in k order, as in kernels_impl.h).
// Q8_0: 2 activation rows x 4 weight rows per tile, 32-byte blocks multiplied
// with the sign trick (|x| * sign(w, x), VPMADDUBSW), exact int32 block sums
// gathered into one vector per tile, then one FMA per block per output.
#include "cpu/kernels_impl.h"

#if defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
#include <cmath>
#include <immintrin.h>

#define MULTIACT_INLINE inline __attribute__((always_inline))

namespace multiact {
namespace kimpl {
namespace {

constexpr int NR = 16;   // output columns per panel: 2 vectors
constexpr int MR = 6;    // output rows per register tile
constexpr int KC = 256;  // k per packed panel (16 KiB)

MULTIACT_INLINE __m256i lane_mask(int64_t n) {  // lanes < n all ones
    const int64_t c = n < 0 ? 0 : n > 8 ? 8 : n;
    return _mm256_cmpgt_epi32(_mm256_set1_epi32((int)c), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

MULTIACT_INLINE void transpose8(__m256 r[8]) {
    __m256 t[8];
    #pragma GCC unroll 16
    for (int i = 0; i < 4; i++) {
        t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    __m256 u[8];
    #pragma GCC unroll 16
    for (int g = 0; g < 2; g++) {
        const __m256d a = _mm256_castps_pd(t[4 * g]), b = _mm256_castps_pd(t[4 * g + 2]);
        const __m256d c = _mm256_castps_pd(t[4 * g + 1]), d = _mm256_castps_pd(t[4 * g + 3]);
        u[4 * g + 0] = _mm256_castpd_ps(_mm256_unpacklo_pd(a, b));
        u[4 * g + 1] = _mm256_castpd_ps(_mm256_unpackhi_pd(a, b));
        u[4 * g + 2] = _mm256_castpd_ps(_mm256_unpacklo_pd(c, d));
        u[4 * g + 3] = _mm256_castpd_ps(_mm256_unpackhi_pd(c, d));
    }
    #pragma GCC unroll 16
    for (int c = 0; c < 4; c++) {
        r[c] = _mm256_permute2f128_ps(u[c], u[4 + c], 0x20);
        r[4 + c] = _mm256_permute2f128_ps(u[c], u[4 + c], 0x31);
    }
}

template <type T> MULTIACT_INLINE __m256 load8(const void* row, int64_t k) {
    if (T == TYPE_F32) return _mm256_loadu_ps(static_cast<const float*>(row) + k);
    const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(static_cast<const uint16_t*>(row) + k));
    if (T == TYPE_F16) return _mm256_cvtph_ps(h);
    return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(h), 16));
}

template <type T> MULTIACT_INLINE float load1(const void* row, int64_t k) {
    if (T == TYPE_F32) return static_cast<const float*>(row)[k];
    const uint16_t h = static_cast<const uint16_t*>(row)[k];
    return T == TYPE_F16 ? f16_to_f32(h) : bf16_to_f32(h);
}

// buf[k][j] = W[n + j][k0 + k] for j < 16, k < kc; rows j >= nv are zero.
template <type T>
void pack_panel(const uint8_t* W, int64_t row_stride, int64_t n, int64_t nv, int64_t k0, int64_t kc, float* buf) {
    #pragma GCC unroll 16
    for (int g = 0; g < NR / 8; g++) {
        const bool full_rows = nv >= g * 8 + 8;
        int64_t kk = 0;
        if (full_rows) {
            for (; kk + 8 <= kc; kk += 8) {
                __m256 r[8];
                #pragma GCC unroll 16
                for (int i = 0; i < 8; i++) r[i] = load8<T>(W + (n + g * 8 + i) * row_stride, k0 + kk);
                transpose8(r);
                #pragma GCC unroll 16
                for (int e = 0; e < 8; e++) _mm256_store_ps(buf + (kk + e) * NR + g * 8, r[e]);
            }
        }
        for (; kk < kc; kk++)
            #pragma GCC unroll 16
            for (int i = 0; i < 8; i++) {
                const int64_t j = g * 8 + i;
                buf[kk * NR + j] = j < nv ? load1<T>(W + (n + j) * row_stride, k0 + kk) : 0.0f;
            }
    }
}

enum epi_kind { EPI_NONE, EPI_BIAS, EPI_ALPHA, EPI_ACCUM };
struct epilogue {
    epi_kind kind;
    const float* bias;
    float alpha;
};

MULTIACT_INLINE __m256 load_cols(const float* p, int64_t nv, __m256i m) {
    return nv >= 8 ? _mm256_loadu_ps(p) : _mm256_maskload_ps(p, m);
}
MULTIACT_INLINE void store_cols(float* p, int64_t nv, __m256i m, __m256 v) {
    if (nv >= 8) _mm256_storeu_ps(p, v);
    else if (nv > 0) _mm256_maskstore_ps(p, m, v);
}

template <int R, bool MASKB>
MULTIACT_INLINE void tile(int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                    int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    const int64_t nvj[2] = {nv, nv - 8};
    const __m256i cm[2] = {lane_mask(nv), lane_mask(nv - 8)};
    __m256 acc[R][2];
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 16
        for (int j = 0; j < 2; j++)
            acc[r][j] = first ? _mm256_setzero_ps() : load_cols(c + r * ldc + 8 * j, nvj[j], cm[j]);
    for (int64_t k = 0; k < kc; k++) {
        __m256 bv[2];
        #pragma GCC unroll 16
        for (int j = 0; j < 2; j++)
            bv[j] = MASKB ? _mm256_maskload_ps(b + k * ldb + 8 * j, cm[j]) : _mm256_loadu_ps(b + k * ldb + 8 * j);
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            const __m256 av = _mm256_broadcast_ss(a + r * lda + k);
            #pragma GCC unroll 16
            for (int j = 0; j < 2; j++) acc[r][j] = _mm256_fmadd_ps(av, bv[j], acc[r][j]);
        }
    }
    if (last && ep.kind != EPI_NONE) {
        #pragma GCC unroll 16
        for (int j = 0; j < 2; j++) {
            if (ep.kind == EPI_BIAS) {
                const __m256 bj = _mm256_maskload_ps(ep.bias + col0 + 8 * j, cm[j]);
                #pragma GCC unroll 16
                for (int r = 0; r < R; r++) acc[r][j] = _mm256_add_ps(acc[r][j], bj);
            } else if (ep.kind == EPI_ALPHA) {
                const __m256 al = _mm256_set1_ps(ep.alpha);
                #pragma GCC unroll 16
                for (int r = 0; r < R; r++) acc[r][j] = _mm256_mul_ps(al, acc[r][j]);
            } else {
                #pragma GCC unroll 16
                for (int r = 0; r < R; r++)
                    acc[r][j] = _mm256_add_ps(_mm256_maskload_ps(c + r * ldc + 8 * j, cm[j]), acc[r][j]);
            }
        }
    }
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 16
        for (int j = 0; j < 2; j++) store_cols(c + r * ldc + 8 * j, nvj[j], cm[j], acc[r][j]);
}

template <bool MASKB>
void tile_rows(int64_t rows, int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
               int64_t ldc, int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    int64_t m = 0;
    for (; m + MR <= rows; m += MR)
        tile<MR, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0);
    switch (rows - m) {
        case 1: tile<1, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 2: tile<2, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 3: tile<3, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 4: tile<4, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        case 5: tile<5, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0); break;
        default: break;
    }
}

template <type T>
void panel_gemm(const uint8_t* W, int64_t row_stride, int64_t K, const float* x, int64_t ldx, int64_t M, float* y,
                int64_t ldy, int64_t n0, int64_t n1, const epilogue& ep) {
    alignas(32) float buf[KC * NR];
    for (int64_t n = n0; n < n1; n += NR) {
        const int64_t nv = n1 - n < NR ? n1 - n : NR;
        for (int64_t k0 = 0;; k0 += KC) {
            const int64_t kc = K - k0 < KC ? K - k0 : KC;
            pack_panel<T>(W, row_stride, n, nv, k0, kc, buf);
            const bool last = k0 + kc >= K;
            tile_rows<false>(M, kc, x + k0, ldx, buf, NR, y + n, ldy, nv, k0 == 0, last, ep, n);
            if (last) break;
        }
    }
}

void linear_fp_avx2(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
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

void gemm_nt_avx2(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                  int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc) {
    const epilogue ep = {EPI_ALPHA, nullptr, alpha};
    panel_gemm<TYPE_F32>(reinterpret_cast<const uint8_t*>(B), ldb * 4, K, A + m0 * lda, lda, m1 - m0,
                         C + m0 * ldc, ldc, n0, n1, ep);
}

void gemm_nn_avx2(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
                  const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    const epilogue ep = {accumulate ? EPI_ACCUM : EPI_NONE, nullptr, 1.0f};
    for (int64_t n = n0; n < n1; n += NR) {
        const int64_t nv = n1 - n < NR ? n1 - n : NR;
        if (nv == NR)
            tile_rows<false>(m1 - m0, K, A + m0 * lda, lda, B + n, ldb, C + m0 * ldc + n, ldc, nv, true, true, ep, n);
        else
            tile_rows<true>(m1 - m0, K, A + m0 * lda, lda, B + n, ldb, C + m0 * ldc + n, ldc, nv, true, true, ep, n);
    }
}

MULTIACT_INLINE float hsum8(__m256 v) {
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_movehdup_ps(s));
    return _mm_cvtss_f32(s);
}

float dot_f32_avx2(int64_t n, const float* x, const float* y) {
    __m256 a0 = _mm256_setzero_ps(), a1 = _mm256_setzero_ps();
    int64_t i = 0;
    for (; i + 16 <= n; i += 16) {
        a0 = _mm256_fmadd_ps(_mm256_loadu_ps(x + i), _mm256_loadu_ps(y + i), a0);
        a1 = _mm256_fmadd_ps(_mm256_loadu_ps(x + i + 8), _mm256_loadu_ps(y + i + 8), a1);
    }
    float acc = hsum8(_mm256_add_ps(a0, a1));
    for (; i < n; i++) acc = std::fma(x[i], y[i], acc);
    return acc;
}

// ---------------------------------------------------------------- Q8_0

// Eight int32 lanes of partial sums of a (x, w) block pair: x * w summed in pairs and quads.
MULTIACT_INLINE __m256i block_pair(__m256i ax, __m256i x, __m256i w) {
    const __m256i p16 = _mm256_maddubs_epi16(ax, _mm256_sign_epi8(w, x));  // |x| * (w * sign x), <= 2 * 127^2
    return _mm256_madd_epi16(p16, _mm256_set1_epi16(1));
}

MULTIACT_INLINE int32_t hsum_i32(__m256i v) {
    __m128i s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0x4e));
    s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0xb1));
    return _mm_cvtsi128_si32(s);
}

MULTIACT_INLINE __m256i load_qs(const block_q8_0& b) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b.qs)); }

// Lane i of the result = the full sum of v[i] (exact: integer adds).
MULTIACT_INLINE __m256i reduce8(const __m256i v[8]) {
    const __m256i t0 = _mm256_hadd_epi32(v[0], v[1]), t1 = _mm256_hadd_epi32(v[2], v[3]);
    const __m256i t2 = _mm256_hadd_epi32(v[4], v[5]), t3 = _mm256_hadd_epi32(v[6], v[7]);
    const __m256i u0 = _mm256_hadd_epi32(t0, t1), u1 = _mm256_hadd_epi32(t2, t3);
    return _mm256_add_epi32(_mm256_permute2x128_si256(u0, u1, 0x20), _mm256_permute2x128_si256(u0, u1, 0x31));
}

// Quantizes one block by the reference rule; q as int8 in the low 32 bytes.
MULTIACT_INLINE float quant_block(const float* x, __m256i* q) {
    const __m256 sign = _mm256_set1_ps(-0.0f);
    __m256 v[4];
    __m256 mx = _mm256_setzero_ps();
    #pragma GCC unroll 16
    for (int i = 0; i < 4; i++) {
        v[i] = _mm256_loadu_ps(x + 8 * i);
        mx = _mm256_max_ps(mx, _mm256_andnot_ps(sign, v[i]));
    }
    __m128 m4 = _mm_max_ps(_mm256_castps256_ps128(mx), _mm256_extractf128_ps(mx, 1));
    m4 = _mm_max_ps(m4, _mm_movehl_ps(m4, m4));
    m4 = _mm_max_ss(m4, _mm_movehdup_ps(m4));
    const float amax = _mm_cvtss_f32(m4);
    const float d = amax / 127.0f;
    const float id = d != 0.0f ? 1.0f / d : 0.0f;
    const __m256 vid = _mm256_set1_ps(id), half = _mm256_set1_ps(0.5f), one = _mm256_set1_ps(1.0f);
    __m256i qi[4];
    #pragma GCC unroll 16
    for (int i = 0; i < 4; i++) {
        const __m256 r = _mm256_mul_ps(v[i], vid);
        const __m256 t = _mm256_round_ps(r, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
        const __m256 f = _mm256_andnot_ps(sign, _mm256_sub_ps(r, t));  // |r - trunc r|, exact
        const __m256 up = _mm256_and_ps(_mm256_cmp_ps(f, half, _CMP_GE_OQ), _mm256_or_ps(one, _mm256_and_ps(r, sign)));
        qi[i] = _mm256_cvttps_epi32(_mm256_add_ps(t, up));
    }
    const __m256i p = _mm256_packs_epi16(_mm256_packs_epi32(qi[0], qi[1]), _mm256_packs_epi32(qi[2], qi[3]));
    *q = _mm256_permutevar8x32_epi32(p, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
    return d;
}

}  // namespace

void quantize_row_q8_0_avx2(const float* x, block_q8_0* y, int64_t n) {
    for (int64_t b = 0; b < n / QK8_0; b++) {
        __m256i q;
        const float d = quant_block(x + b * QK8_0, &q);
        y[b].d = f32_to_f16(d);
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(y[b].qs), q);
    }
}

// Activations: M rows of block_q8_0, then (64-byte aligned) their scales as f32 [M][nb].
static int64_t q8_scales_offset(int64_t M, int64_t nb) {
    return (int64_t)align_up((uint64_t)(M * nb) * sizeof(block_q8_0), 64);
}
size_t q8_x_bytes_avx2(int64_t M, int64_t K) {
    return (size_t)(q8_scales_offset(M, K / QK8_0) + M * (K / QK8_0) * 4);
}

void q8_prepare_avx2(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t M, void* xq) {
    const int64_t nb = K / QK8_0;
    block_q8_0* q = static_cast<block_q8_0*>(xq);
    float* d = reinterpret_cast<float*>(static_cast<uint8_t*>(xq) + q8_scales_offset(M, nb));
    for (int64_t m = m0; m < m1; m++) {
        quantize_row_q8_0_avx2(x + m * ldx, q + m * nb, K);
        for (int64_t b = 0; b < nb; b++) d[m * nb + b] = f16_to_f32(q[m * nb + b].d);
    }
}

float dot_q8_0_avx2(int64_t n, const block_q8_0* x, const block_q8_0* y) {
    float acc = 0.0f;
    for (int64_t b = 0; b < n / QK8_0; b++) {
        const __m256i xv = load_qs(x[b]);
        const int32_t s = hsum_i32(block_pair(_mm256_sign_epi8(xv, xv), xv, load_qs(y[b])));
        acc = std::fma((float)s, f16_to_f32(x[b].d) * f16_to_f32(y[b].d), acc);
    }
    return acc;
}

// Tiles of 2 activation rows x 4 weight rows; out-of-range rows are clamped
// to a valid one and their results dropped. Scales: f32 from the activation
// layout, and the 4 weight rows' converted per chunk of blocks on the stack.
void linear_q8_avx2(const weight& W, const float* bias, const void* xqv, int64_t M, float* y, int64_t ldy,
                    int64_t n0, int64_t n1) {
    constexpr int64_t CB = 128;  // blocks per chunk of weight scales
    const int64_t nb = W.cols / QK8_0;
    const block_q8_0* xb = static_cast<const block_q8_0*>(xqv);
    const float* xd = reinterpret_cast<const float*>(static_cast<const uint8_t*>(xqv) + q8_scales_offset(M, nb));
    const block_q8_0* wb = static_cast<const block_q8_0*>(W.data);
    alignas(32) float wd[CB * 4];
    for (int64_t n = n0; n < n1; n += 4) {
        const block_q8_0* wr[4];
        for (int j = 0; j < 4; j++) wr[j] = wb + (n + j < n1 ? n + j : n1 - 1) * nb;
        for (int64_t m = 0; m < M; m += 2) {
            const int64_t m2 = m + 1 < M ? m + 1 : m;
            const block_q8_0* xr[2] = {xb + m * nb, xb + m2 * nb};
            const float* dr[2] = {xd + m * nb, xd + m2 * nb};
            __m256 acc = _mm256_setzero_ps();
            for (int64_t c0 = 0; c0 < nb; c0 += CB) {
                const int64_t ce = nb - c0 < CB ? nb - c0 : CB;
                if (m == 0 || nb > CB)
                    for (int64_t b = 0; b < ce; b++)
                        for (int j = 0; j < 4; j++) wd[b * 4 + j] = f16_to_f32(wr[j][c0 + b].d);
                for (int64_t b = c0; b < c0 + ce; b++) {
                    __m256i part[8];
                    #pragma GCC unroll 2
                    for (int i = 0; i < 2; i++) {
                        const __m256i xv = load_qs(xr[i][b]), ax = _mm256_sign_epi8(xv, xv);
                        #pragma GCC unroll 4
                        for (int j = 0; j < 4; j++) part[i * 4 + j] = block_pair(ax, xv, load_qs(wr[j][b]));
                    }
                    const __m256 isum = _mm256_cvtepi32_ps(reduce8(part));
                    const __m256 dx = _mm256_set_m128(_mm_set1_ps(dr[1][b]), _mm_set1_ps(dr[0][b]));
                    const __m256 sc = _mm256_mul_ps(dx, _mm256_broadcast_ps(reinterpret_cast<const __m128*>(wd + (b - c0) * 4)));
                    acc = _mm256_fmadd_ps(isum, sc, acc);
                }
            }
            alignas(32) float out[8];
            _mm256_store_ps(out, acc);
            for (int i = 0; i < 2 && m + i < M; i++)
                for (int j = 0; j < 4 && n + j < n1; j++)
                    y[(m + i) * ldy + n + j] = bias ? out[i * 4 + j] + bias[n + j] : out[i * 4 + j];
        }
    }
}

const ktable kt_avx2 = {
    "avx2+fma",   linear_fp_avx2, q8_x_bytes_avx2, q8_prepare_avx2, linear_q8_avx2,
    gemm_nt_avx2, gemm_nn_avx2,   dot_f32_avx2,      dot_q8_0_avx2,   quantize_row_q8_0_avx2,
};

}  // namespace kimpl
}  // namespace multiact
#endif
