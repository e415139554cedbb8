// mathf.cpp — double-precision log, exp, sin/cos of the library (mathf.h):
// Taylor or atanh series whose coefficients are exact rationals (each rounded
// once, at compile time), Cody-Waite reductions with split constants, explicit
// fma; from libm only exact operations (fma, fabs, copysign). Constants: pi/2
// in 33 + 33 + 53 bits, ln 2 in 42 + 53 bits (so k * hi is exact for the k
// that occur), computed with mpmath at 120 bits.
#include "core/mathf.h"

namespace multiact {
namespace mathf {

namespace {

const double kPio2_1 = 0x1.921fb54400000p+0, kPio2_2 = 0x1.0b4611a600000p-34, kPio2_3 = 0x1.3198a2e037074p-69;
const double kPio2Hi = 0x1.921fb54442d18p+0, kPio2Lo = 0x1.1a62633145c07p-54;  // pi/2 = hi + lo
const double kTwoOverPi = 0x1.45f306dc9c883p-1;
const double kLn2Hi = 0x1.62e42fefa3800p-1, kLn2Lo = 0x1.ef35793c76730p-45;
const double kInvLn2 = 0x1.71547652b82fep+0;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

inline uint64_t bits_of(double x) {
    uint64_t b;
    std::memcpy(&b, &x, 8);
    return b;
}
inline double from_bits(uint64_t b) {
    double x;
    std::memcpy(&x, &b, 8);
    return x;
}
inline bool finite(double x) { return (bits_of(x) & 0x7ff0000000000000ull) != 0x7ff0000000000000ull; }
// Nearest integer, ties to even, |x| < 2^51.
inline double rint_d(double x) {
    const double big = 6755399441055744.0;  // 1.5 * 2^52
    return std::copysign((std::fabs(x) + big) - big, x);
}
// 2^k for integral k in [-1022, 1023].
inline double pow2_d(int64_t k) { return from_bits((uint64_t)(k + 1023) << 52); }

// sin and cos of |r| <= pi/4 (+ a little): Taylor series to r^19 / r^20
// (remainders below 1e-19 relative), Horner in z = r^2.
void sincos_poly(double r, double* s, double* c) {
    const double z = r * r;
    double p = -1.0 / 121645100408832000.0;     // -1/19!
    p = std::fma(p, z, 1.0 / 355687428096000.0);  // 1/17!
    p = std::fma(p, z, -1.0 / 1307674368000.0);
    p = std::fma(p, z, 1.0 / 6227020800.0);
    p = std::fma(p, z, -1.0 / 39916800.0);
    p = std::fma(p, z, 1.0 / 362880.0);
    p = std::fma(p, z, -1.0 / 5040.0);
    p = std::fma(p, z, 1.0 / 120.0);
    p = std::fma(p, z, -1.0 / 6.0);
    *s = std::fma(r * z, p, r);
    double q = 1.0 / 2432902008176640000.0;      // 1/20!
    q = std::fma(q, z, -1.0 / 6402373705728000.0);  // -1/18!
    q = std::fma(q, z, 1.0 / 20922789888000.0);
    q = std::fma(q, z, -1.0 / 87178291200.0);
    q = std::fma(q, z, 1.0 / 479001600.0);
    q = std::fma(q, z, -1.0 / 3628800.0);
    q = std::fma(q, z, 1.0 / 40320.0);
    q = std::fma(q, z, -1.0 / 720.0);
    q = std::fma(q, z, 1.0 / 24.0);
    *c = std::fma(z, std::fma(z, q, -0.5), 1.0);
}

// (sin, cos) of r + quadrant * pi/2.
void by_quadrant(int64_t quadrant, double sr, double cr, double* s, double* c) {
    switch (quadrant & 3) {
        case 0: *s = sr; *c = cr; break;
        case 1: *s = cr; *c = -sr; break;
        case 2: *s = -sr; *c = -cr; break;
        default: *s = -cr; *c = sr; break;
    }
}

// ---- double-double (hi + lo, |lo| <= ulp(hi) / 2)
struct dd {
    double h, l;
};
inline dd two_sum(double a, double b) {
    const double s = a + b, bb = s - a;
    return {s, (a - (s - bb)) + (b - bb)};
}
inline dd norm(double h, double l) {
    const double s = h + l;
    return {s, l - (s - h)};
}
inline dd add(dd x, dd y) {
    const dd s = two_sum(x.h, y.h);
    return norm(s.h, s.l + (x.l + y.l));
}
inline dd mul(dd x, dd y) {
    const double p = x.h * y.h, e = std::fma(x.h, y.h, -p);
    return norm(p, e + (x.h * y.l + x.l * y.h));
}
inline dd div_small(dd x, double d) {  // x / d
    const double q1 = x.h / d;
    const double p = q1 * d, pe = std::fma(q1, d, -p);
    const double q2 = (((x.h - p) - pe) + x.l) / d;
    return norm(q1, q2);
}
inline dd neg(dd x) { return {-x.h, -x.l}; }

}  // namespace

double log_d(double x) {
    if (!(x > 0.0)) return x == 0.0 ? -std::numeric_limits<double>::infinity() : kNaN;
    if (!finite(x)) return x;
    int64_t e = 0;
    if (x < 0x1p-1022) {  // subnormal
        x *= 0x1p54;
        e = -54;
    }
    const uint64_t b = bits_of(x);
    e += (int64_t)((b >> 52) & 0x7ff) - 1023;
    double m = from_bits((b & 0x000fffffffffffffull) | 0x3ff0000000000000ull);  // [1, 2)
    if (m > 0x1.6a09e667f3bcdp+0) {  // sqrt 2
        m *= 0.5;
        e += 1;
    }
    // log(1 + f) = 2 atanh(s), s = f / (2 + f); 2s = f - s f, so log(1 + f) = f - s (f - T(s^2)),
    // T(z) = sum_k 2 z^k / (2k + 1); |s| <= 0.1716, terms to z^10 (remainder < 1e-17 relative).
    const double f = m - 1.0, s = f / (2.0 + f), z = s * s;
    double t = 2.0 / 21.0;
    t = std::fma(t, z, 2.0 / 19.0);
    t = std::fma(t, z, 2.0 / 17.0);
    t = std::fma(t, z, 2.0 / 15.0);
    t = std::fma(t, z, 2.0 / 13.0);
    t = std::fma(t, z, 2.0 / 11.0);
    t = std::fma(t, z, 2.0 / 9.0);
    t = std::fma(t, z, 2.0 / 7.0);
    t = std::fma(t, z, 2.0 / 5.0);
    t = std::fma(t, z, 2.0 / 3.0);
    t *= z;
    const double ed = (double)e;
    const double lo = std::fma(ed, kLn2Lo, -(s * (f - t)));
    return ed * kLn2Hi + (f + lo);
}

double exp_d(double x) {
    if (x != x) return x;
    if (x > 709.782712893384) return std::numeric_limits<double>::infinity();
    if (x < -745.1332191019412) return 0.0;
    const double k = rint_d(x * kInvLn2);
    double r = std::fma(-k, kLn2Hi, x);
    r = std::fma(-k, kLn2Lo, r);
    // Taylor to r^13, |r| <= 0.347: remainder < 5e-18 relative.
    double p = 1.0 / 6227020800.0;
    p = std::fma(p, r, 1.0 / 479001600.0);
    p = std::fma(p, r, 1.0 / 39916800.0);
    p = std::fma(p, r, 1.0 / 3628800.0);
    p = std::fma(p, r, 1.0 / 362880.0);
    p = std::fma(p, r, 1.0 / 40320.0);
    p = std::fma(p, r, 1.0 / 5040.0);
    p = std::fma(p, r, 1.0 / 720.0);
    p = std::fma(p, r, 1.0 / 120.0);
    p = std::fma(p, r, 1.0 / 24.0);
    p = std::fma(p, r, 1.0 / 6.0);
    p = std::fma(p, r, 0.5);
    p = std::fma(p, r, 1.0);
    p = std::fma(p, r, 1.0);
    const int64_t ki = (int64_t)k;
    if (ki >= -1022 && ki <= 1023) return p * pow2_d(ki);
    const int64_t k1 = ki / 2;  // results near the ends of the range: two exact steps
    return (p * pow2_d(k1)) * pow2_d(ki - k1);
}

void sincos_d(double x, double* s, double* c) {
    if (!finite(x) || std::fabs(x) > 0x1p20) {
        *s = *c = kNaN;
        return;
    }
    const double k = rint_d(x * kTwoOverPi);
    double r = std::fma(-k, kPio2_1, x);
    r = std::fma(-k, kPio2_2, r);
    r = std::fma(-k, kPio2_3, r);
    double sr, cr;
    sincos_poly(r, &sr, &cr);
    by_quadrant((int64_t)k, sr, cr, s, c);
}

void sincos_2pi_d(double u, double* s, double* c) {
    if (!(u >= 0.0 && u <= 1.0)) {
        *s = *c = kNaN;
        return;
    }
    const double t = 4.0 * u, j = rint_d(t), f = t - j;  // exact: f in [-1/2, 1/2]
    const double r = std::fma(f, kPio2Hi, f * kPio2Lo);
    double sr, cr;
    sincos_poly(r, &sr, &cr);
    by_quadrant((int64_t)j, sr, cr, s, c);
}

double cos_cr(double x) {
    if (!finite(x) || std::fabs(x) > 0x1p20) return kNaN;
    const double k = rint_d(x * kTwoOverPi);
    // r = x - k pi/2 in double-double: k * kPio2_1 and k * kPio2_2 are exact, x - k kPio2_1 too.
    const double r1 = x - k * kPio2_1;
    dd r = add(two_sum(r1, -(k * kPio2_2)), dd{-(k * kPio2_3), 0.0});
    const dd z = mul(r, r);
    const int64_t q = (int64_t)k & 3;
    // q even: cos r = sum (-1)^i z^i / (2i)!; q odd: sin r = r sum (-1)^i z^i / (2i + 1)!.
    dd term = (q & 1) ? r : dd{1.0, 0.0}, sum = term;
    for (int i = 1; i <= 16; i++) {
        const double d = (q & 1) ? (double)(2 * i) * (double)(2 * i + 1) : (double)(2 * i - 1) * (double)(2 * i);
        term = neg(div_small(mul(term, z), d));
        sum = add(sum, term);
    }
    // cos(r + q pi/2) = cos r, -sin r, -cos r, sin r.
    return (q == 1 || q == 2) ? -(sum.h + sum.l) : sum.h + sum.l;
}

void sincos_f(float x, float* s, float* c) {
    double sd, cd;
    sincos_d((double)x, &sd, &cd);
    *s = (float)sd;
    *c = (float)cd;
}

}  // namespace mathf
}  // namespace multiact
