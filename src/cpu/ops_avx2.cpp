// ops_avx2.cpp — AVX2 + FMA twins of the ops row kernels (see ops_vec.h).
#include "cpu/ops_isa.h"

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>

#include "cpu/ops_vec.h"

namespace multiact {
namespace avx2 {

struct V {
    using f = __m256;
    using m = __m256;
    static constexpr int W = 8;
    static f zero() { return _mm256_setzero_ps(); }
    static f set1(float a) { return _mm256_set1_ps(a); }
    static f load(const float* p) { return _mm256_loadu_ps(p); }
    static void store(float* p, f a) { _mm256_storeu_ps(p, a); }
    static __m256i lanes(int n) {
        return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    }
    static f load_n(const float* p, int n) { return _mm256_maskload_ps(p, lanes(n)); }
    static void store_n(float* p, f a, int n) { _mm256_maskstore_ps(p, lanes(n), a); }
    static m first_n(int n) { return _mm256_castsi256_ps(lanes(n)); }
    static f add(f a, f b) { return _mm256_add_ps(a, b); }
    static f sub(f a, f b) { return _mm256_sub_ps(a, b); }
    static f mul(f a, f b) { return _mm256_mul_ps(a, b); }
    static f div(f a, f b) { return _mm256_div_ps(a, b); }
    static f fma(f a, f b, f c) { return _mm256_fmadd_ps(a, b, c); }
    static f max(f a, f b) { return _mm256_max_ps(a, b); }
    static f min(f a, f b) { return _mm256_min_ps(a, b); }
    static f abs(f a) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), a); }
    static m lt(f a, f b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    static m gt(f a, f b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    static m ge(f a, f b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    static f sel(m k, f a, f b) { return _mm256_blendv_ps(b, a, k); }
    static f rint(f a) { return _mm256_round_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
    static f pow2i(f n) {
        const __m256i e = _mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127));
        return _mm256_castsi256_ps(_mm256_slli_epi32(e, 23));
    }
    static m keys(const uint8_t* b) {
        const __m256i v = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(b)));
        return _mm256_castsi256_ps(
            _mm256_xor_si256(_mm256_cmpeq_epi32(v, _mm256_setzero_si256()), _mm256_set1_epi32(-1)));
    }
    static float hsum(f a) {
        const __m128 s = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
        const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
    static float hmax(f a) {
        const __m128 s = _mm_max_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
        const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_max_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
};

extern const ops_isa table;
const ops_isa table = vec::make_table<V>("avx2+fma");

}  // namespace avx2
}  // namespace multiact
#endif
