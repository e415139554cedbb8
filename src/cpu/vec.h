// vec.h — f32 vector traits, one struct per ISA, the only place the generic
// SIMD code (vec_rows.h, vec_gemm.h) meets intrinsics. Include only from the
// isa_<isa>.cpp files, which are compiled with the ISA's flags.
//
// A traits type V provides: f (vector), m (lane mask), W (lanes);
// zero/set1/load/store; load_n/store_n (the first n lanes, any n; other lanes
// read as 0, memory past them untouched); first_n(n); add/sub/mul/div/fma
// (a*b+c)/max/min (a > b ? a : b, a < b ? a : b: x86's rule on every ISA)/abs;
// lt/gt/ge; sel(m, a, b) = m ? a : b; rint (nearest even); pow2i(n) = 2^n for
// integral n in [-126, 127]; keys(W mask bytes) = lanes whose byte is non-zero;
// hsum/hmax folding halves (lane j with j + W/2, then j + W/4, ... down to
// lanes 0 and 1, lower operand first), the order of mathf.h's lane; load_f16 /
// load_bf16 (W halves widened to f32, exactly); transpose(r[W]) (in place).
#pragma once

#include <cstdint>

#if defined(__x86_64__) || defined(__i386__)
// GCC 12's AVX-512 headers trip -Wuninitialized on their own _mm512_undefined_* (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>
#pragma GCC diagnostic pop
#elif defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#endif

#define MULTIACT_INLINE inline __attribute__((always_inline))
#define MULTIACT_VI static MULTIACT_INLINE

namespace multiact {
namespace vec {
namespace {

#if defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
struct avx2 {
    using f = __m256;
    using m = __m256;
    static constexpr int W = 8;
    MULTIACT_VI f zero() { return _mm256_setzero_ps(); }
    MULTIACT_VI f set1(float a) { return _mm256_set1_ps(a); }
    MULTIACT_VI f load(const float* p) { return _mm256_loadu_ps(p); }
    MULTIACT_VI void store(float* p, f a) { _mm256_storeu_ps(p, a); }
    MULTIACT_VI __m256i lanes(int64_t n) {  // lanes < n all ones
        const int c = n < 0 ? 0 : n > 8 ? 8 : (int)n;
        return _mm256_cmpgt_epi32(_mm256_set1_epi32(c), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    }
    MULTIACT_VI f load_n(const float* p, int64_t n) { return _mm256_maskload_ps(p, lanes(n)); }
    MULTIACT_VI void store_n(float* p, f a, int64_t n) { _mm256_maskstore_ps(p, lanes(n), a); }
    MULTIACT_VI m first_n(int64_t n) { return _mm256_castsi256_ps(lanes(n)); }
    MULTIACT_VI f add(f a, f b) { return _mm256_add_ps(a, b); }
    MULTIACT_VI f sub(f a, f b) { return _mm256_sub_ps(a, b); }
    MULTIACT_VI f mul(f a, f b) { return _mm256_mul_ps(a, b); }
    MULTIACT_VI f div(f a, f b) { return _mm256_div_ps(a, b); }
    MULTIACT_VI f fma(f a, f b, f c) { return _mm256_fmadd_ps(a, b, c); }
    MULTIACT_VI f max(f a, f b) { return _mm256_max_ps(a, b); }
    MULTIACT_VI f min(f a, f b) { return _mm256_min_ps(a, b); }
    MULTIACT_VI f abs(f a) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), a); }
    MULTIACT_VI m lt(f a, f b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    MULTIACT_VI m gt(f a, f b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    MULTIACT_VI m ge(f a, f b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    MULTIACT_VI f sel(m k, f a, f b) { return _mm256_blendv_ps(b, a, k); }
    MULTIACT_VI f rint(f a) { return _mm256_round_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
    MULTIACT_VI f pow2i(f n) {
        const __m256i e = _mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127));
        return _mm256_castsi256_ps(_mm256_slli_epi32(e, 23));
    }
    MULTIACT_VI m keys(const uint8_t* b) {
        const __m256i v = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(b)));
        return _mm256_castsi256_ps(
            _mm256_xor_si256(_mm256_cmpeq_epi32(v, _mm256_setzero_si256()), _mm256_set1_epi32(-1)));
    }
    MULTIACT_VI float hsum(f a) {
        const __m128 s = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
        const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
    MULTIACT_VI float hmax(f a) {
        const __m128 s = _mm_max_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
        const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_max_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
    MULTIACT_VI f load_f16(const uint16_t* p) { return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))); }
    MULTIACT_VI f load_bf16(const uint16_t* p) {
        const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
        return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(h), 16));
    }
    MULTIACT_VI void transpose(f r[8]) {
        f t[8], u[8];
        #pragma GCC unroll 16
        for (int i = 0; i < 4; i++) {
            t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
            t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
        }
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
};
#endif

#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
struct avx512 {
    using f = __m512;
    using m = __mmask16;
    static constexpr int W = 16;
    MULTIACT_VI f zero() { return _mm512_setzero_ps(); }
    MULTIACT_VI f set1(float a) { return _mm512_set1_ps(a); }
    MULTIACT_VI f load(const float* p) { return _mm512_loadu_ps(p); }
    MULTIACT_VI void store(float* p, f a) { _mm512_storeu_ps(p, a); }
    MULTIACT_VI m first_n(int64_t n) { return n >= 16 ? (m)0xffff : n <= 0 ? (m)0 : (m)((1u << n) - 1u); }
    MULTIACT_VI f load_n(const float* p, int64_t n) { return _mm512_maskz_loadu_ps(first_n(n), p); }
    MULTIACT_VI void store_n(float* p, f a, int64_t n) { _mm512_mask_storeu_ps(p, first_n(n), a); }
    MULTIACT_VI f add(f a, f b) { return _mm512_add_ps(a, b); }
    MULTIACT_VI f sub(f a, f b) { return _mm512_sub_ps(a, b); }
    MULTIACT_VI f mul(f a, f b) { return _mm512_mul_ps(a, b); }
    MULTIACT_VI f div(f a, f b) { return _mm512_div_ps(a, b); }
    MULTIACT_VI f fma(f a, f b, f c) { return _mm512_fmadd_ps(a, b, c); }
    MULTIACT_VI f max(f a, f b) { return _mm512_max_ps(a, b); }
    MULTIACT_VI f min(f a, f b) { return _mm512_min_ps(a, b); }
    MULTIACT_VI f abs(f a) {
        return _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(a), _mm512_set1_epi32(0x7fffffff)));
    }
    MULTIACT_VI m lt(f a, f b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    MULTIACT_VI m gt(f a, f b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    MULTIACT_VI m ge(f a, f b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    MULTIACT_VI f sel(m k, f a, f b) { return _mm512_mask_blend_ps(k, b, a); }
    MULTIACT_VI f rint(f a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
    MULTIACT_VI f pow2i(f n) {
        const __m512i e = _mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127));
        return _mm512_castsi512_ps(_mm512_slli_epi32(e, 23));
    }
    MULTIACT_VI m keys(const uint8_t* b) {
        const __m512i v = _mm512_cvtepu8_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b)));
        return _mm512_test_epi32_mask(v, v);
    }
    // Fixed reduction tree: halves folded 256, 128, 64, 32 bits.
    MULTIACT_VI float hsum(f a) {
        const __m256 h = _mm256_add_ps(_mm512_castps512_ps256(a),
                                       _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(a), 1)));
        const __m128 s = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
        const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
    MULTIACT_VI float hmax(f a) {
        const __m256 h = _mm256_max_ps(_mm512_castps512_ps256(a),
                                       _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(a), 1)));
        const __m128 s = _mm_max_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
        const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
        return _mm_cvtss_f32(_mm_max_ss(t, _mm_shuffle_ps(t, t, 1)));
    }
    MULTIACT_VI f load_f16(const uint16_t* p) {
        return _mm512_cvtph_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
    }
    MULTIACT_VI f load_bf16(const uint16_t* p) {
        const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
        return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(h), 16));
    }
    MULTIACT_VI void transpose(f r[16]) {
        f t[16], u[16];
        #pragma GCC unroll 16
        for (int i = 0; i < 8; i++) {
            t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
            t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
        }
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
            const f v = _mm512_shuffle_f32x4(u[c], u[4 + c], 0x44), v2 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0xEE);
            const f w = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0x44);
            const f w2 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0xEE);
            r[0 + c] = _mm512_shuffle_f32x4(v, w, 0x88);
            r[4 + c] = _mm512_shuffle_f32x4(v, w, 0xDD);
            r[8 + c] = _mm512_shuffle_f32x4(v2, w2, 0x88);
            r[12 + c] = _mm512_shuffle_f32x4(v2, w2, 0xDD);
        }
    }
};
#endif

#if defined(__aarch64__) && defined(__ARM_NEON)
struct neon {
    using f = float32x4_t;
    using m = uint32x4_t;
    static constexpr int W = 4;
    MULTIACT_VI f zero() { return vdupq_n_f32(0.0f); }
    MULTIACT_VI f set1(float a) { return vdupq_n_f32(a); }
    MULTIACT_VI f load(const float* p) { return vld1q_f32(p); }
    MULTIACT_VI void store(float* p, f a) { vst1q_f32(p, a); }
    MULTIACT_VI f load_n(const float* p, int64_t n) {
        float t[4] = {0, 0, 0, 0};
        for (int64_t i = 0; i < n && i < 4; i++) t[i] = p[i];
        return vld1q_f32(t);
    }
    MULTIACT_VI void store_n(float* p, f a, int64_t n) {
        float t[4];
        vst1q_f32(t, a);
        for (int64_t i = 0; i < n && i < 4; i++) p[i] = t[i];
    }
    MULTIACT_VI m first_n(int64_t n) {
        const uint32_t idx[4] = {0, 1, 2, 3};
        const uint32_t c = n < 0 ? 0u : n > 4 ? 4u : (uint32_t)n;
        return vcltq_u32(vld1q_u32(idx), vdupq_n_u32(c));
    }
    MULTIACT_VI f add(f a, f b) { return vaddq_f32(a, b); }
    MULTIACT_VI f sub(f a, f b) { return vsubq_f32(a, b); }
    MULTIACT_VI f mul(f a, f b) { return vmulq_f32(a, b); }
    MULTIACT_VI f div(f a, f b) { return vdivq_f32(a, b); }
    MULTIACT_VI f fma(f a, f b, f c) { return vfmaq_f32(c, a, b); }
    // x86's MAXPS/MINPS rule (a > b ? a : b), not FMAX: NaN and signed zeros pick the same operand.
    MULTIACT_VI f max(f a, f b) { return vbslq_f32(vcgtq_f32(a, b), a, b); }
    MULTIACT_VI f min(f a, f b) { return vbslq_f32(vcltq_f32(a, b), a, b); }
    MULTIACT_VI f abs(f a) { return vabsq_f32(a); }
    MULTIACT_VI m lt(f a, f b) { return vcltq_f32(a, b); }
    MULTIACT_VI m gt(f a, f b) { return vcgtq_f32(a, b); }
    MULTIACT_VI m ge(f a, f b) { return vcgeq_f32(a, b); }
    MULTIACT_VI f sel(m k, f a, f b) { return vbslq_f32(k, a, b); }
    MULTIACT_VI f rint(f a) { return vrndnq_f32(a); }
    MULTIACT_VI f pow2i(f n) {
        const int32x4_t e = vaddq_s32(vcvtnq_s32_f32(n), vdupq_n_s32(127));
        return vreinterpretq_f32_s32(vshlq_n_s32(e, 23));
    }
    MULTIACT_VI m keys(const uint8_t* b) {
        const uint32_t w[4] = {b[0], b[1], b[2], b[3]};
        return vtstq_u32(vld1q_u32(w), vld1q_u32(w));
    }
    // Halves folded (lane j with j + 2, then j + 1), as on x86; not FADDP's pairwise order.
    MULTIACT_VI float hsum(f a) {
        const float32x2_t p = vadd_f32(vget_low_f32(a), vget_high_f32(a));
        return vget_lane_f32(p, 0) + vget_lane_f32(p, 1);
    }
    MULTIACT_VI float hmax(f a) {
        const float32x2_t lo = vget_low_f32(a), hi = vget_high_f32(a);
        const float32x2_t p = vbsl_f32(vcgt_f32(lo, hi), lo, hi);
        const float p0 = vget_lane_f32(p, 0), p1 = vget_lane_f32(p, 1);
        return p0 > p1 ? p0 : p1;
    }
    MULTIACT_VI f load_f16(const uint16_t* p) { return vcvt_f32_f16(vreinterpret_f16_u16(vld1_u16(p))); }
    MULTIACT_VI f load_bf16(const uint16_t* p) { return vreinterpretq_f32_u32(vshll_n_u16(vld1_u16(p), 16)); }
    MULTIACT_VI void transpose(f r[4]) {
        const float32x4x2_t a = vtrnq_f32(r[0], r[1]), b = vtrnq_f32(r[2], r[3]);
        r[0] = vcombine_f32(vget_low_f32(a.val[0]), vget_low_f32(b.val[0]));
        r[1] = vcombine_f32(vget_low_f32(a.val[1]), vget_low_f32(b.val[1]));
        r[2] = vcombine_f32(vget_high_f32(a.val[0]), vget_high_f32(b.val[0]));
        r[3] = vcombine_f32(vget_high_f32(a.val[1]), vget_high_f32(b.val[1]));
    }
};
#endif

}  // namespace
}  // namespace vec
}  // namespace multiact
