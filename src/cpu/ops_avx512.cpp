// ops_avx512.cpp — AVX-512F twins of the ops row kernels (see ops_vec.h).
#include "cpu/ops_isa.h"

#if defined(__AVX512F__)
// GCC 12 warns on the intrinsics' own `__Y = __Y` placeholders (GCC bug 105593).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include "cpu/ops_vec.h"

namespace multiact {
namespace avx512 {

struct V {
    using f = __m512;
    using m = __mmask16;
    static constexpr int W = 16;
    static f zero() { return _mm512_setzero_ps(); }
    static f set1(float a) { return _mm512_set1_ps(a); }
    static f load(const float* p) { return _mm512_loadu_ps(p); }
    static void store(float* p, f a) { _mm512_storeu_ps(p, a); }
    static m first_n(int n) { return (m)((1u << n) - 1u); }
    static f load_n(const float* p, int n) { return _mm512_maskz_loadu_ps(first_n(n), p); }
    static void store_n(float* p, f a, int n) { _mm512_mask_storeu_ps(p, first_n(n), a); }
    static f add(f a, f b) { return _mm512_add_ps(a, b); }
    static f sub(f a, f b) { return _mm512_sub_ps(a, b); }
    static f mul(f a, f b) { return _mm512_mul_ps(a, b); }
    static f div(f a, f b) { return _mm512_div_ps(a, b); }
    static f fma(f a, f b, f c) { return _mm512_fmadd_ps(a, b, c); }
    static f max(f a, f b) { return _mm512_max_ps(a, b); }
    static f min(f a, f b) { return _mm512_min_ps(a, b); }
    static f abs(f a) { return _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(a), _mm512_set1_epi32(0x7fffffff))); }
    static m lt(f a, f b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    static m gt(f a, f b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    static m ge(f a, f b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    static f sel(m k, f a, f b) { return _mm512_mask_blend_ps(k, b, a); }
    static f rint(f a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
    static f pow2i(f n) {
        const __m512i e = _mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127));
        return _mm512_castsi512_ps(_mm512_slli_epi32(e, 23));
    }
    static m keys(const uint8_t* b) {
        const __m512i v = _mm512_cvtepu8_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b)));
        return _mm512_test_epi32_mask(v, v);
    }
    // Fixed reduction tree: halves folded 256, 128, 64, 32 bits.
    static float hsum(f a) {
        const __m256 h = _mm256_add_ps(_mm512_castps512_ps256(a),
                                       _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(a), 1)));
        const __m128 s = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
        const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
    static float hmax(f a) {
        const __m256 h = _mm256_max_ps(_mm512_castps512_ps256(a),
                                       _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(a), 1)));
        const __m128 s = _mm_max_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
        const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_max_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
};

extern const ops_isa table;
const ops_isa table = vec::make_table<V>("avx512");

}  // namespace avx512
}  // namespace multiact
#endif
