// kernels_avx512.cpp — AVX-512 (F/BW/VL/DQ) kernels; the int8 GEMM uses
// VNNI (VPDPBUSD) through a function-level target so a run-time dispatch
// build compiles it without global VNNI flags.
//
// f32/f16/bf16 linear: W panels of 64 rows x 128 k are transposed (and
// widened to f32) into a stack buffer, then a 6 x 64 register tile runs a
// broadcast-FMA loop over k: one FMA chain per output element, in k order.
#include "cpu/kernels_impl.h"

#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
// GCC 12's AVX-512 headers trip -Wuninitialized on their own _mm512_undefined_* (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <cmath>
#include <immintrin.h>
#pragma GCC diagnostic pop

#define MULTIACT_INLINE inline __attribute__((always_inline))

namespace multiact {
namespace kimpl {
namespace {

// Measured: 6 x 64 with k chunks of 128 (32 KiB panel) is at least as fast as 8 x 48, 12 x 32, k = 256.
constexpr int NV = 4;          // vectors of output columns per panel
constexpr int NR = 16 * NV;    // output columns per panel
constexpr int MR = 6;          // output rows per register tile
constexpr int KC = 128;        // k per packed panel

MULTIACT_INLINE __mmask16 tail_mask(int64_t n) {
    return n >= 16 ? (__mmask16)0xffff : n <= 0 ? (__mmask16)0 : (__mmask16)((1u << n) - 1);
}

// In-place transpose of a 16 x 16 f32 block held in 16 registers.
MULTIACT_INLINE void transpose16(__m512 r[16]) {
    __m512 t[16];
    #pragma GCC unroll 16
    for (int i = 0; i < 8; i++) {
        t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    __m512 u[16];
    #pragma GCC unroll 16
    for (int g = 0; g < 4; g++) {
        const __m512d a = _mm512_castps_pd(t[4 * g]), b = _mm512_castps_pd(t[4 * g + 2]);
        const __m512d c = _mm512_castps_pd(t[4 * g + 1]), d = _mm512_castps_pd(t[4 * g + 3]);
        u[4 * g + 0] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, b));
        u[4 * g + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, b));
        u[4 * g + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(c, d));
        u[4 * g + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(c, d));
    }
    #pragma GCC unroll 16
    for (int c = 0; c < 4; c++) {
        const __m512 v = _mm512_shuffle_f32x4(u[c], u[4 + c], 0x44), v2 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0xEE);
        const __m512 w = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0x44);
        const __m512 w2 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0xEE);
        r[0 + c] = _mm512_shuffle_f32x4(v, w, 0x88);
        r[4 + c] = _mm512_shuffle_f32x4(v, w, 0xDD);
        r[8 + c] = _mm512_shuffle_f32x4(v2, w2, 0x88);
        r[12 + c] = _mm512_shuffle_f32x4(v2, w2, 0xDD);
    }
}

// 16 consecutive weights of one row as f32 (masked lanes read as 0).
template <type T> MULTIACT_INLINE __m512 load16(const void* row, int64_t k, __mmask16 m) {
    if (T == TYPE_F32) return _mm512_maskz_loadu_ps(m, static_cast<const float*>(row) + k);
    const __m256i h = _mm256_maskz_loadu_epi16(m, static_cast<const uint16_t*>(row) + k);
    if (T == TYPE_F16) return _mm512_cvtph_ps(h);
    return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(h), 16));
}

// buf[k][j] = W[n + j][k0 + k] for j < 64, k < kc; rows j >= nv are zero.
template <type T>
void pack_panel(const uint8_t* W, int64_t row_stride, int64_t n, int64_t nv, int64_t k0, int64_t kc, float* buf) {
    #pragma GCC unroll 16
    for (int g = 0; g < NR / 16; g++) {
        for (int64_t kk = 0; kk < kc; kk += 16) {
            const __mmask16 km = tail_mask(kc - kk);
            __m512 r[16];
            #pragma GCC unroll 16
            for (int i = 0; i < 16; i++) {
                const int64_t j = g * 16 + i;
                r[i] = j < nv ? load16<T>(W + (n + j) * row_stride, k0 + kk, km) : _mm512_setzero_ps();
            }
            transpose16(r);
            const int64_t ke = kc - kk < 16 ? kc - kk : 16;
            for (int64_t e = 0; e < ke; e++) _mm512_store_ps(buf + (kk + e) * NR + g * 16, r[e]);
        }
    }
}

enum epi_kind { EPI_NONE, EPI_BIAS, EPI_ALPHA, EPI_ACCUM };
struct epilogue {
    epi_kind kind;
    const float* bias;  // indexed by output column
    float alpha;
};

// c[0:R, 0:nv] (+)= a[0:R, 0:kc] * b[0:kc, 0:64]; first: start from 0, else from c;
// last: apply the epilogue. MASKB: b has only nv valid columns in memory.
template <int R, bool MASKB>
MULTIACT_INLINE void tile(int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                    int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    __mmask16 cm[NV];
    #pragma GCC unroll 16
    for (int j = 0; j < NV; j++) cm[j] = tail_mask(nv - 16 * j);
    __m512 acc[R][NV];
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 16
        for (int j = 0; j < NV; j++)
            acc[r][j] = first ? _mm512_setzero_ps() : _mm512_maskz_loadu_ps(cm[j], c + r * ldc + 16 * j);
    for (int64_t k = 0; k < kc; k++) {
        __m512 bv[NV];
        #pragma GCC unroll 16
        for (int j = 0; j < NV; j++)
            bv[j] = MASKB ? _mm512_maskz_loadu_ps(cm[j], b + k * ldb + 16 * j) : _mm512_loadu_ps(b + k * ldb + 16 * j);
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            const __m512 av = _mm512_set1_ps(a[r * lda + k]);
            #pragma GCC unroll 16
            for (int j = 0; j < NV; j++) acc[r][j] = _mm512_fmadd_ps(av, bv[j], acc[r][j]);
        }
    }
    if (last && ep.kind != EPI_NONE) {
        #pragma GCC unroll 16
        for (int j = 0; j < NV; j++) {
            if (ep.kind == EPI_BIAS) {
                const __m512 bj = _mm512_maskz_loadu_ps(cm[j], ep.bias + col0 + 16 * j);
                #pragma GCC unroll 16
                for (int r = 0; r < R; r++) acc[r][j] = _mm512_add_ps(acc[r][j], bj);
            } else if (ep.kind == EPI_ALPHA) {
                const __m512 al = _mm512_set1_ps(ep.alpha);
                #pragma GCC unroll 16
                for (int r = 0; r < R; r++) acc[r][j] = _mm512_mul_ps(al, acc[r][j]);
            } else {
                #pragma GCC unroll 16
                for (int r = 0; r < R; r++)
                    acc[r][j] = _mm512_add_ps(_mm512_maskz_loadu_ps(cm[j], c + r * ldc + 16 * j), acc[r][j]);
            }
        }
    }
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 16
        for (int j = 0; j < NV; j++) _mm512_mask_storeu_ps(c + r * ldc + 16 * j, cm[j], acc[r][j]);
}

// The last rows (fewer than MR) of a tile_rows call.
template <int R, bool MASKB>
MULTIACT_INLINE void tile_tail(int64_t rows, int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
                         int64_t ldc, int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    if (rows == R) {
        tile<R, MASKB>(kc, a, lda, b, ldb, c, ldc, nv, first, last, ep, col0);
    } else if constexpr (R > 1) {
        tile_tail<R - 1, MASKB>(rows, kc, a, lda, b, ldb, c, ldc, nv, first, last, ep, col0);
    }
}

template <bool MASKB>
void tile_rows(int64_t rows, int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
               int64_t ldc, int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
    int64_t m = 0;
    for (; m + MR <= rows; m += MR)
        tile<MR, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0);
    if (m < rows)
        tile_tail<MR - 1, MASKB>(rows - m, kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0);
}

// y[0:M, n0:n1] for weight rows of type T (row_stride bytes apart), K columns.
template <type T>
void panel_gemm(const uint8_t* W, int64_t row_stride, int64_t K, const float* x, int64_t ldx, int64_t M, float* y,
                int64_t ldy, int64_t n0, int64_t n1, const epilogue& ep) {
    alignas(64) float buf[KC * NR];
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

void linear_fp_avx512(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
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

void gemm_nt_avx512(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                    int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc) {
    const epilogue ep = {EPI_ALPHA, nullptr, alpha};
    panel_gemm<TYPE_F32>(reinterpret_cast<const uint8_t*>(B), ldb * 4, K, A + m0 * lda, lda, m1 - m0,
                         C + m0 * ldc, ldc, n0, n1, ep);
}

void gemm_nn_avx512(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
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

float dot_f32_avx512(int64_t n, const float* x, const float* y) {
    __m512 a0 = _mm512_setzero_ps(), a1 = _mm512_setzero_ps();
    int64_t i = 0;
    for (; i + 32 <= n; i += 32) {
        a0 = _mm512_fmadd_ps(_mm512_loadu_ps(x + i), _mm512_loadu_ps(y + i), a0);
        a1 = _mm512_fmadd_ps(_mm512_loadu_ps(x + i + 16), _mm512_loadu_ps(y + i + 16), a1);
    }
    for (; i < n; i += 16) {
        const __mmask16 m = tail_mask(n - i);
        a0 = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(m, x + i), _mm512_maskz_loadu_ps(m, y + i), a0);
    }
    return _mm512_reduce_add_ps(_mm512_add_ps(a0, a1));
}

// ---------------------------------------------------------------- Q8_0 activations

// One block of 32: the reference rule (d = amax / 127, q = round half away
// from zero of x * (1 / d)) on vectors; returns d and the two halves of q as int32.
MULTIACT_INLINE float quant_block(const float* x, __m512i* q0, __m512i* q1) {
    const __m512 x0 = _mm512_loadu_ps(x), x1 = _mm512_loadu_ps(x + 16);
    const float amax = _mm512_reduce_max_ps(_mm512_max_ps(_mm512_abs_ps(x0), _mm512_abs_ps(x1)));
    const float d = amax / 127.0f;
    const float id = d != 0.0f ? 1.0f / d : 0.0f;
    const __m512 vid = _mm512_set1_ps(id), half = _mm512_set1_ps(0.5f);
    #pragma GCC unroll 16
    for (int h = 0; h < 2; h++) {
        const __m512 r = _mm512_mul_ps(h ? x1 : x0, vid);
        const __m512 t = _mm512_roundscale_ps(r, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
        const __m512 f = _mm512_sub_ps(r, t);  // exact
        const __mmask16 up = _mm512_cmp_ps_mask(_mm512_abs_ps(f), half, _CMP_GE_OQ);
        const __m512 one = _mm512_or_ps(_mm512_set1_ps(1.0f), _mm512_and_ps(r, _mm512_set1_ps(-0.0f)));
        const __m512i qi = _mm512_cvttps_epi32(_mm512_mask_add_ps(t, up, t, one));
        *(h ? q1 : q0) = qi;
    }
    return d;
}

void quantize_row_q8_0_avx512(const float* x, block_q8_0* y, int64_t n) {
    for (int64_t b = 0; b < n / QK8_0; b++) {
        __m512i q0, q1;
        const float d = quant_block(x + b * QK8_0, &q0, &q1);
        y[b].d = f32_to_f16(d);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(y[b].qs), _mm512_cvtepi32_epi8(q0));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(y[b].qs + 16), _mm512_cvtepi32_epi8(q1));
    }
}

size_t q8u_x_bytes(int64_t M, int64_t K) { return (size_t)(M * q8u_layout(K).row_stride); }

void q8u_prepare(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t, void* xq) {
    const q8u_layout L(K);
    const __m128i bias = _mm_set1_epi8((char)0x80);
    for (int64_t m = m0; m < m1; m++) {
        float* d = L.d(xq, m);
        uint8_t* q = L.q(xq, m);
        for (int64_t b = 0; b < L.nb; b++) {
            __m512i q0, q1;
            d[b] = f16_to_f32(f32_to_f16(quant_block(x + m * ldx + b * QK8_0, &q0, &q1)));
            _mm_storeu_si128(reinterpret_cast<__m128i*>(q + b * QK8_0), _mm_xor_si128(_mm512_cvtepi32_epi8(q0), bias));
            _mm_storeu_si128(reinterpret_cast<__m128i*>(q + b * QK8_0 + 16),
                             _mm_xor_si128(_mm512_cvtepi32_epi8(q1), bias));
        }
    }
}

// ---------------------------------------------------------------- Q8_0 x Q8_0 with VPDPBUSD
// Activations are q + 128 as u8 (q8u_layout); the int32 accumulator of each
// block starts at -128 * sum(w) so it ends at the exact signed dot product.
// Packed weight block for 16 * QV rows: qs as [8 groups][rows][4 bytes], then
// f32 scales [rows], then int32 corrections [rows].
#define MULTIACT_VNNI __attribute__((target("avx512vnni")))

// Tile shapes measured on the target (Zen-class AVX-512): 2 x 6 beat 3 x 4, 4 x 3, 1 x 12, 2 x 8.
constexpr int QV = 2;                        // vectors (16 weight rows each) per panel
constexpr int QROWS = 16 * QV;
constexpr int QMR = 6;                       // activation rows per tile
constexpr int QBLK = QV * (512 + 64 + 64);   // packed bytes per block
constexpr int QKB = 16;                      // blocks per packed chunk (20 KiB)

MULTIACT_VNNI void pack_q8_panel(const uint8_t* W, int64_t rs, int64_t n, int64_t nv, int64_t b0, int64_t nbc,
                           uint8_t* panel) {
    const __m512i idx = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                           _mm512_set1_epi32((int)rs));
    const __m512i ones = _mm512_set1_epi8(1), zero = _mm512_setzero_si512();
    #pragma GCC unroll 16
    for (int v = 0; v < QV; v++) {
        const __mmask16 rm = tail_mask(nv - 16 * v);
        for (int64_t b = 0; b < nbc; b++) {
            uint8_t* pb = panel + b * QBLK;
            const uint8_t* base = W + (n + 16 * v) * rs + (b0 + b) * (int64_t)sizeof(block_q8_0);
            __m512i s = zero;
            #pragma GCC unroll 16
            for (int g = 0; g < 8; g++) {
                const __m512i wg = _mm512_mask_i32gather_epi32(zero, rm, idx, base + 2 + 4 * g, 1);
                _mm512_store_si512(reinterpret_cast<__m512i*>(pb + (g * QV + v) * 64), wg);
                s = _mm512_dpbusd_epi32(s, ones, wg);
            }
            const __m512i dh = _mm512_mask_i32gather_epi32(zero, rm, idx, base, 1);
            _mm512_store_ps(reinterpret_cast<float*>(pb + QV * 512 + v * 64), _mm512_cvtph_ps(_mm512_cvtepi32_epi16(dh)));
            _mm512_store_si512(reinterpret_cast<__m512i*>(pb + QV * 576 + v * 64), _mm512_sub_epi32(zero, _mm512_slli_epi32(s, 7)));
        }
    }
}

MULTIACT_INLINE int32_t load_i32(const uint8_t* p) {
    int32_t v;
    std::memcpy(&v, p, 4);
    return v;
}

// y[0:R, 0:nv] over blocks [b0, b0 + nbc) of activation rows xq (q bytes) / xd (scales), rows xs bytes apart.
template <int R>
MULTIACT_VNNI MULTIACT_INLINE void q8_tile(int64_t nbc, const uint8_t* panel, const uint8_t* xq, const float* xd, int64_t xs,
                               float* y, int64_t ldy, int64_t nv, bool first, bool last, const float* bias) {
    __mmask16 cm[QV];
    #pragma GCC unroll 16
    for (int v = 0; v < QV; v++) cm[v] = tail_mask(nv - 16 * v);
    __m512 facc[R][QV];
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 16
        for (int v = 0; v < QV; v++)
            facc[r][v] = first ? _mm512_setzero_ps() : _mm512_maskz_loadu_ps(cm[v], y + r * ldy + 16 * v);
    for (int64_t b = 0; b < nbc; b++) {
        const uint8_t* pb = panel + b * QBLK;
        __m512i iacc[R][QV];
        #pragma GCC unroll 16
        for (int v = 0; v < QV; v++) {
            const __m512i c = _mm512_load_si512(reinterpret_cast<const __m512i*>(pb + QV * 576 + v * 64));
            #pragma GCC unroll 16
            for (int r = 0; r < R; r++) iacc[r][v] = c;
        }
        #pragma GCC unroll 16
        for (int g = 0; g < 8; g++) {
            __m512i w[QV];
            #pragma GCC unroll 16
            for (int v = 0; v < QV; v++) w[v] = _mm512_load_si512(reinterpret_cast<const __m512i*>(pb + (g * QV + v) * 64));
            #pragma GCC unroll 16
            for (int r = 0; r < R; r++) {
                const __m512i xb = _mm512_set1_epi32(load_i32(xq + r * xs + b * QK8_0 + 4 * g));
                #pragma GCC unroll 16
                for (int v = 0; v < QV; v++) iacc[r][v] = _mm512_dpbusd_epi32(iacc[r][v], xb, w[v]);
            }
        }
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            const __m512 dx = _mm512_set1_ps(*reinterpret_cast<const float*>(reinterpret_cast<const uint8_t*>(xd + b) + r * xs));
            #pragma GCC unroll 16
            for (int v = 0; v < QV; v++) {
                const __m512 sc = _mm512_mul_ps(dx, _mm512_load_ps(reinterpret_cast<const float*>(pb + QV * 512 + v * 64)));
                facc[r][v] = _mm512_fmadd_ps(_mm512_cvtepi32_ps(iacc[r][v]), sc, facc[r][v]);
            }
        }
    }
    #pragma GCC unroll 16
    for (int v = 0; v < QV; v++) {
        const __m512 bv = last && bias ? _mm512_maskz_loadu_ps(cm[v], bias + 16 * v) : _mm512_setzero_ps();
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            if (last && bias) facc[r][v] = _mm512_add_ps(facc[r][v], bv);
            _mm512_mask_storeu_ps(y + r * ldy + 16 * v, cm[v], facc[r][v]);
        }
    }
}

template <int R>
MULTIACT_VNNI MULTIACT_INLINE void q8_tail(int64_t rows, int64_t nbc, const uint8_t* panel, const uint8_t* xq, const float* xd,
                               int64_t xs, float* y, int64_t ldy, int64_t nv, bool first, bool last, const float* bias) {
    if (rows == R) {
        q8_tile<R>(nbc, panel, xq, xd, xs, y, ldy, nv, first, last, bias);
    } else if constexpr (R > 1) {
        q8_tail<R - 1>(rows, nbc, panel, xq, xd, xs, y, ldy, nv, first, last, bias);
    }
}

MULTIACT_VNNI void linear_q8_vnni(const weight& W, const float* bias, const void* xqv, int64_t M, float* y, int64_t ldy,
                            int64_t n0, int64_t n1) {
    const int64_t rs = row_bytes(TYPE_Q8_0, W.cols);
    if (rs > (1 << 26)) {  // gather offsets are int32
        linear_q8_scalar(W, bias, xqv, M, y, ldy, n0, n1);
        return;
    }
    const q8u_layout L(W.cols);
    const uint8_t* w = static_cast<const uint8_t*>(W.data);
    alignas(64) uint8_t panel[QKB * QBLK];
    for (int64_t n = n0; n < n1; n += QROWS) {
        const int64_t nv = n1 - n < QROWS ? n1 - n : QROWS;
        for (int64_t b0 = 0;; b0 += QKB) {
            const int64_t nbc = L.nb - b0 < QKB ? L.nb - b0 : QKB;
            pack_q8_panel(w, rs, n, nv, b0, nbc, panel);
            const bool first = b0 == 0, last = b0 + nbc >= L.nb;
            const float* bn = bias ? bias + n : nullptr;
            int64_t m = 0;
            for (; m + QMR <= M; m += QMR)
                q8_tile<QMR>(nbc, panel, L.q(xqv, m) + b0 * QK8_0, L.d(xqv, m) + b0, L.row_stride, y + m * ldy + n, ldy,
                             nv, first, last, bn);
            if (m < M)
                q8_tail<QMR - 1>(M - m, nbc, panel, L.q(xqv, m) + b0 * QK8_0, L.d(xqv, m) + b0, L.row_stride,
                                 y + m * ldy + n, ldy, nv, first, last, bn);
            if (last) break;
        }
    }
}

}  // namespace

const ktable kt_avx512 = {
    "avx512",       linear_fp_avx512, q8_x_bytes_avx2,        q8_prepare_avx2,          linear_q8_avx2,
    gemm_nt_avx512, gemm_nn_avx512,   dot_f32_avx512,         dot_q8_0_avx2,            quantize_row_q8_0_avx512,
};
const ktable kt_avx512_vnni = {
    "avx512+vnni",  linear_fp_avx512, q8u_x_bytes,            q8u_prepare,              linear_q8_vnni,
    gemm_nt_avx512, gemm_nn_avx512,   dot_f32_avx512,         dot_q8_0_avx2,            quantize_row_q8_0_avx512,
};

}  // namespace kimpl
}  // namespace multiact
#endif
