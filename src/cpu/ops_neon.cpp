// ops_neon.cpp — AArch64 NEON twins of the ops row kernels (see ops_vec.h).
#include "cpu/ops_isa.h"

#if defined(__ARM_NEON) && defined(__aarch64__)
#include <arm_neon.h>

#include "cpu/ops_vec.h"

namespace multiact {
namespace neon {

struct V {
    using f = float32x4_t;
    using m = uint32x4_t;
    static constexpr int W = 4;
    static f zero() { return vdupq_n_f32(0.0f); }
    static f set1(float a) { return vdupq_n_f32(a); }
    static f load(const float* p) { return vld1q_f32(p); }
    static void store(float* p, f a) { vst1q_f32(p, a); }
    static f load_n(const float* p, int n) {
        float t[4] = {0, 0, 0, 0};
        for (int i = 0; i < n; i++) t[i] = p[i];
        return vld1q_f32(t);
    }
    static void store_n(float* p, f a, int n) {
        float t[4];
        vst1q_f32(t, a);
        for (int i = 0; i < n; i++) p[i] = t[i];
    }
    static m first_n(int n) {
        const uint32_t idx[4] = {0, 1, 2, 3};
        return vcltq_u32(vld1q_u32(idx), vdupq_n_u32((uint32_t)n));
    }
    static f add(f a, f b) { return vaddq_f32(a, b); }
    static f sub(f a, f b) { return vsubq_f32(a, b); }
    static f mul(f a, f b) { return vmulq_f32(a, b); }
    static f div(f a, f b) { return vdivq_f32(a, b); }
    static f fma(f a, f b, f c) { return vfmaq_f32(c, a, b); }
    static f max(f a, f b) { return vmaxq_f32(a, b); }
    static f min(f a, f b) { return vminq_f32(a, b); }
    static f abs(f a) { return vabsq_f32(a); }
    static m lt(f a, f b) { return vcltq_f32(a, b); }
    static m gt(f a, f b) { return vcgtq_f32(a, b); }
    static m ge(f a, f b) { return vcgeq_f32(a, b); }
    static f sel(m k, f a, f b) { return vbslq_f32(k, a, b); }
    static f rint(f a) { return vrndnq_f32(a); }
    static f pow2i(f n) {
        const int32x4_t e = vaddq_s32(vcvtnq_s32_f32(n), vdupq_n_s32(127));
        return vreinterpretq_f32_s32(vshlq_n_s32(e, 23));
    }
    static m keys(const uint8_t* b) {
        const uint32_t w[4] = {b[0], b[1], b[2], b[3]};
        return vtstq_u32(vld1q_u32(w), vld1q_u32(w));
    }
    static float hsum(f a) { return vaddvq_f32(a); }
    static float hmax(f a) { return vmaxvq_f32(a); }
};

extern const ops_isa table;
const ops_isa table = vec::make_table<V>("neon");

}  // namespace neon
}  // namespace multiact
#endif
