// mathf.h — the library's own elementary functions, so that no result depends
// on the C library's exp/erf/tanh/log/sin/cos (which round differently on
// x86-64 and aarch64 glibc). Only IEEE-exact operations are used (+ - * /,
// fma, sqrt, comparisons, bit tricks), so every target computes the same bits
// (docs/determinism.md §2).
//
// The float functions are templates over a lane-traits type: `lane` below (one
// float) or a SIMD traits type of cpu/vec.h, which has the same interface. The
// scalar and the vector versions are therefore one text, evaluated with the
// same operations in the same order: bit-identical lane for lane.
// Maximum errors (test/test_mathf.cpp and docs/determinism.md §2.3): exp 1.05 ulp
// on [-87.3, 88] (0 below -87.3365, +inf above 88.7228, e^88 on (88, 88.7228]);
// phi 7.8 ulp; gelu 6.2 ulp; silu, sigmoid 2.0 ulp; tanh 1.3 ulp; gelu_grad
// 1.1e-7 relative to max(1, |value|).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace multiact {
namespace mathf {

// One float as a vector of width 1. max/min/sel follow x86's MAXPS/MINPS rule
// (a > b ? a : b), which the NEON traits copy, so NaN and signed zeros pick the
// same operand everywhere.
struct lane {
    using f = float;
    using m = bool;
    static constexpr int W = 1;
    static inline f zero() { return 0.0f; }
    static inline f set1(float a) { return a; }
    static inline f add(f a, f b) { return a + b; }
    static inline f sub(f a, f b) { return a - b; }
    static inline f mul(f a, f b) { return a * b; }
    static inline f div(f a, f b) { return a / b; }
    static inline f fma(f a, f b, f c) { return std::fma(a, b, c); }
    static inline f max(f a, f b) { return a > b ? a : b; }
    static inline f min(f a, f b) { return a < b ? a : b; }
    static inline f abs(f a) { return std::fabs(a); }
    static inline m lt(f a, f b) { return a < b; }
    static inline m gt(f a, f b) { return a > b; }
    static inline m ge(f a, f b) { return a >= b; }
    static inline f sel(m k, f a, f b) { return k ? a : b; }
    // Nearest, ties to even, for |a| < 2^22 (all callers); the sign of a zero is kept.
    static inline f rint(f a) {
        const float big = 12582912.0f;  // 1.5 * 2^23
        return std::copysign((std::fabs(a) + big) - big, a);
    }
    // 2^n for integral n in [-126, 127].
    static inline f pow2i(f n) {
        const uint32_t b = (uint32_t)((int32_t)n + 127) << 23;
        float r;
        std::memcpy(&r, &b, 4);
        return r;
    }
};

// e^x: x = n ln2 + r (Cody-Waite, two constants), |r| <= ln2/2, then a degree-6
// polynomial (relative error 2e-9 on that interval), scaled by 2^n.
template <class V> inline typename V::f exp(typename V::f x) {
    using f = typename V::f;
    const f xc = V::min(V::max(x, V::set1(-87.33654f)), V::set1(88.0f));
    const f n = V::rint(V::mul(xc, V::set1(1.44269504088896341f)));
    f r = V::fma(n, V::set1(-0.693359375f), xc);
    r = V::fma(n, V::set1(2.12194440e-4f), r);
    f p = V::set1(1.382942059e-03f);
    p = V::fma(p, r, V::set1(8.374771520e-03f));
    p = V::fma(p, r, V::set1(4.166835803e-02f));
    p = V::fma(p, r, V::set1(1.666642083e-01f));
    p = V::fma(p, r, V::set1(4.999999149e-01f));
    p = V::fma(p, r, V::set1(1.000000036e+00f));
    p = V::fma(p, r, V::set1(1.0f));
    f y = V::mul(p, V::pow2i(n));
    y = V::sel(V::lt(x, V::set1(-87.33654f)), V::zero(), y);
    return V::sel(V::gt(x, V::set1(88.72283f)), V::set1(std::numeric_limits<float>::infinity()), y);
}

// Phi(x), the standard normal CDF = 0.5 erfc(-x / sqrt 2). With z = x / sqrt 2:
//   |z| < 0.875: 0.5 + 0.5 z P(z^2), erf(z) = z P(z^2) fitted for relative error 1e-8;
//   else E = erfc(|z|) = e^(-z^2) Q(1 / (1 + |z|/2)), Q fitted on [0.875, 9.5]
//   (relative 1e-8), Phi = 1 - E/2 (x >= 0) or E/2 (x < 0). z^2 = x^2 / 2 is
//   carried as hi + lo (fma residual), e^(-z^2) = e^(-hi) (1 - lo), so the tail
//   keeps its relative accuracy.
template <class V> inline typename V::f phi(typename V::f xin) {
    using f = typename V::f;
    const f half = V::set1(0.5f), one = V::set1(1.0f);
    const f x = V::min(V::max(xin, V::set1(-16.0f)), V::set1(16.0f));  // Phi is 0 or 1 in float beyond; x^2 stays finite
    const f z = V::mul(x, V::set1(0.70710678118654752f));
    const f az = V::abs(z);
    const f x2 = V::mul(x, x);
    const f h = V::mul(x2, half), hl = V::mul(V::fma(x, x, V::sub(V::zero(), x2)), half);  // z^2 = h + hl
    f p = V::set1(-6.235148378e-04f);
    p = V::fma(p, h, V::set1(5.038736103e-03f));
    p = V::fma(p, h, V::set1(-2.679630374e-02f));
    p = V::fma(p, h, V::set1(1.128260819e-01f));
    p = V::fma(p, h, V::set1(-3.761256915e-01f));
    p = V::fma(p, h, V::set1(1.128379163e+00f));
    const f small = V::fma(V::mul(z, half), p, half);
    const f u = V::div(one, V::fma(az, half, one));
    f q = V::set1(7.379177390e-02f);
    q = V::fma(q, u, V::set1(-1.627546442e-01f));
    q = V::fma(q, u, V::set1(-4.758690582e-03f));
    q = V::fma(q, u, V::set1(1.275330684e-01f));
    q = V::fma(q, u, V::set1(1.480031951e-01f));
    q = V::fma(q, u, V::set1(2.557927434e-01f));
    q = V::fma(q, u, V::set1(2.805076206e-01f));
    q = V::fma(q, u, V::set1(2.822453099e-01f));
    q = V::fma(q, u, V::set1(-5.959344973e-06f));
    f e = exp<V>(V::sub(V::zero(), h));
    e = V::fma(V::sub(V::zero(), hl), e, e);
    const f hE = V::mul(V::mul(e, q), half);
    const f big = V::sel(V::ge(x, V::zero()), V::sub(one, hE), hE);
    return V::sel(V::lt(az, V::set1(0.875f)), small, big);
}

// Exact GELU x Phi(x) and its derivative Phi(x) + x phi(x), phi(x) = e^(-x^2/2) / sqrt(2 pi).
template <class V> inline typename V::f gelu(typename V::f x) { return V::mul(x, phi<V>(x)); }
template <class V> inline typename V::f gelu_grad(typename V::f x) {
    const typename V::f d = V::mul(exp<V>(V::mul(V::mul(x, x), V::set1(-0.5f))), V::set1(0.398942280401432678f));
    return V::fma(x, d, phi<V>(x));
}

// 1 / (1 + e^-x) and x / (1 + e^-x).
template <class V> inline typename V::f sigmoid(typename V::f x) {
    return V::div(V::set1(1.0f), V::add(V::set1(1.0f), exp<V>(V::sub(V::zero(), x))));
}
template <class V> inline typename V::f silu(typename V::f x) {
    return V::div(x, V::add(V::set1(1.0f), exp<V>(V::sub(V::zero(), x))));
}

// tanh: |x| < 0.55: x + x^3 R(x^2), R fitted (relative 3e-11 in double);
// else sign(x) (1 - 2 / (e^(2|x|) + 1)).
template <class V> inline typename V::f tanh(typename V::f x) {
    using f = typename V::f;
    const f ax = V::abs(x), x2 = V::mul(x, x);
    f r = V::set1(2.4016280377e-03f);
    r = V::fma(r, x2, V::set1(-8.4193551214e-03f));
    r = V::fma(r, x2, V::set1(2.1784712735e-02f));
    r = V::fma(r, x2, V::set1(-5.3959954458e-02f));
    r = V::fma(r, x2, V::set1(1.3333295891e-01f));
    r = V::fma(r, x2, V::set1(-3.3333332775e-01f));
    const f small = V::fma(V::mul(x, x2), r, x);
    const f t = V::sub(V::set1(1.0f), V::div(V::set1(2.0f), V::add(exp<V>(V::add(ax, ax)), V::set1(1.0f))));
    const f big = V::sel(V::lt(x, V::zero()), V::sub(V::zero(), t), t);
    return V::sel(V::lt(ax, V::set1(0.55f)), small, big);
}

// Scalar entries.
inline float exp_f(float x) { return exp<lane>(x); }
inline float phi_f(float x) { return phi<lane>(x); }
inline float gelu_f(float x) { return gelu<lane>(x); }
inline float gelu_grad_f(float x) { return gelu_grad<lane>(x); }
inline float sigmoid_f(float x) { return sigmoid<lane>(x); }
inline float silu_f(float x) { return silu<lane>(x); }
inline float tanh_f(float x) { return tanh<lane>(x); }

// ---- double precision (mathf.cpp): the noise, the schedule, motion recovery.
// Non-finite or out-of-domain arguments give NaN (log of 0 gives -inf).
double log_d(double x);                         // x > 0; <= 1 ulp
double exp_d(double x);                         // <= 1 ulp; 0 below -745.2, inf above 709.78
void sincos_d(double x, double* s, double* c);  // <= 1 ulp for |x| < 2^20
void sincos_2pi_d(double u, double* s, double* c);  // sin, cos of 2 pi u, u in [0, 1]: reduction exact
// cos by double-double evaluation (error ~1e-30 relative), so correctly rounded
// in practice; |x| < 2^20. For the diffusion schedule, whose betas amplify
// any rounding difference of cos.
double cos_cr(double x);
// float sin and cos of x through sincos_d, each rounded once.
void sincos_f(float x, float* s, float* c);

}  // namespace mathf
}  // namespace multiact
