// isa_avx2.cpp — the AVX2 + FMA + F16C backend.
//
// f32/f16/bf16 GEMM: vec_gemm.h with 6 x 16 register tiles (2 vectors) and
// panels of 256 k; row kernels: vec_rows.h.
// Q8_0: 2 activation rows x 4 weight rows per tile, 32-byte blocks multiplied
// with the sign trick (|x| * sign(w, x), VPMADDUBSW), exact int32 block sums
// gathered into one vector per tile, then one FMA per block per output.
#include "cpu/isa.h"

#if MULTIACT_BUILD_AVX2
#if !(defined(__AVX2__) && defined(__FMA__) && defined(__F16C__))
#error "isa_avx2.cpp needs -mavx2 -mfma -mf16c (the Makefile adds them when MULTIACT_DISPATCH=1)"
#endif
#include <cmath>

#include "cpu/vec.h"
#include "cpu/vec_gemm.h"
#include "cpu/vec_rows.h"

namespace multiact {
namespace isa {
namespace {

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

using V = vec::avx2;
using G = vec::gemm<V, 2, 6, 256>;  // 16 KiB panel

const backend be_avx2 = {
    "avx2",
    G::linear_fp,
    q8_x_bytes_avx2,
    q8_prepare_avx2,
    linear_q8_avx2,
    G::gemm_nt,
    G::gemm_nn,
    vec::dot_f32<V>,
    dot_q8_0_avx2,
    quantize_row_q8_0_avx2,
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
    linear_bf16_fma256,
};

}  // namespace isa
}  // namespace multiact
#endif
