// test_mathf.cpp — the library's own elementary functions (src/core/mathf.h)
// against libm in double (float functions) and long double (double functions),
// their special values, and recorded values that every target must reproduce
// (the noise and the schedule: docs/determinism.md §6).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

#include "core/mathf.h"
#include "core/rng.h"
#include "model/schedule.h"

namespace mf = multiact::mathf;

namespace {

// One float ulp at |t| (subnormal spacing below FLT_MIN).
double ulp_f(double t) {
    const double a = std::fabs(t);
    if (a < 0x1p-126) return 0x1p-149;
    int e;
    std::frexp((float)a, &e);
    return std::ldexp(1.0, e - 24);
}
double ulp_d(long double t) {
    const double a = std::fabs((double)t);
    if (a < 0x1p-1022) return 0x1p-1074;
    int e;
    std::frexp(a, &e);
    return std::ldexp(1.0, e - 53);
}

// Max error over every float in [lo, hi] whose bit pattern is a multiple of `stride` apart
// (both signs): in ulp, or with rel1 = |y - t| / max(1, |t|).
template <class F, class R> double max_err_f(float lo, float hi, uint32_t stride, F f, R ref, bool rel1 = false) {
    double worst = 0;
    for (int neg = 0; neg < 2; neg++) {
        const float lim = neg ? -lo : hi;
        if (lim <= 0) continue;
        uint32_t top;
        std::memcpy(&top, &lim, 4);
        for (uint32_t b = 0; b <= top; b += stride) {
            const uint32_t bb = b | (neg ? 0x80000000u : 0u);
            float x;
            std::memcpy(&x, &bb, 4);
            const double t = ref((double)x), y = f(x);
            double e = std::fabs(y - t);
            if (rel1) e /= std::fmax(1.0, std::fabs(t));
            else e = t == 0 ? (y == 0 ? 0 : 1e30) : e / ulp_f(t);
            worst = std::fmax(worst, e);
        }
    }
    return worst;
}

uint64_t fnv1a(const void* p, size_t n, uint64_t h = 1469598103934665603ull) {
    const uint8_t* b = static_cast<const uint8_t*>(p);
    for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

const double kS2 = 0.70710678118654752440;

}  // namespace

TEST_CASE("mathf: float functions against libm in double (max ulp over a sweep of every 4099th float)") {
    const uint32_t st = 4099;
    const double e_exp = max_err_f(-87.33f, 88.0f, st, mf::exp_f, [](double x) { return std::exp(x); });
    const double e_gelu = max_err_f(-13.0f, 13.0f, st, mf::gelu_f, [](double x) { return 0.5 * x * std::erfc(-x * kS2); });
    const double e_phi = max_err_f(-13.0f, 13.0f, st, mf::phi_f, [](double x) { return 0.5 * std::erfc(-x * kS2); });
    const double e_silu = max_err_f(-80.0f, 80.0f, st, mf::silu_f, [](double x) { return x / (1 + std::exp(-x)); });
    const double e_sig = max_err_f(-80.0f, 80.0f, st, mf::sigmoid_f, [](double x) { return 1 / (1 + std::exp(-x)); });
    const double e_tanh = max_err_f(-20.0f, 20.0f, st, mf::tanh_f, [](double x) { return std::tanh(x); });
    // The derivative of GELU crosses 0 near x = -0.7518: error relative to max(1, |value|).
    const double e_gg = max_err_f(-13.0f, 13.0f, st, mf::gelu_grad_f, [](double x) {
        return 0.5 * std::erfc(-x * kS2) + x * std::exp(-0.5 * x * x) * 0.39894228040143267794;
    }, true);
    MESSAGE("max ulp: exp " << e_exp << ", gelu " << e_gelu << ", phi " << e_phi << ", silu " << e_silu << ", sigmoid "
                            << e_sig << ", tanh " << e_tanh << "; gelu' rel1 " << e_gg);
    CHECK(e_exp <= 1.1);
    CHECK(e_gelu <= 8.0);
    CHECK(e_phi <= 8.0);
    CHECK(e_silu <= 3.0);
    CHECK(e_sig <= 3.0);
    CHECK(e_tanh <= 2.0);
    CHECK(e_gg <= 3e-7);
}

TEST_CASE("mathf: float special values") {
    const float inf = std::numeric_limits<float>::infinity();
    CHECK(mf::exp_f(0.0f) == 1.0f);
    CHECK(mf::exp_f(-0.0f) == 1.0f);
    CHECK(mf::exp_f(-inf) == 0.0f);
    CHECK(mf::exp_f(-100.0f) == 0.0f);
    CHECK(mf::exp_f(inf) == inf);
    CHECK(mf::exp_f(89.0f) == inf);
    CHECK(mf::exp_f(1.0f) == doctest::Approx(2.718281828).epsilon(1e-7));
    CHECK(mf::gelu_f(0.0f) == 0.0f);
    CHECK(mf::gelu_f(20.0f) == 20.0f);
    CHECK(mf::gelu_f(-20.0f) == 0.0f);
    CHECK(mf::phi_f(0.0f) == 0.5f);
    CHECK(mf::silu_f(0.0f) == 0.0f);
    CHECK(mf::silu_f(100.0f) == 100.0f);
    CHECK(mf::sigmoid_f(0.0f) == 0.5f);
    CHECK(mf::sigmoid_f(100.0f) == 1.0f);
    CHECK(mf::tanh_f(0.0f) == 0.0f);
    CHECK(mf::tanh_f(30.0f) == 1.0f);
    CHECK(mf::tanh_f(-30.0f) == -1.0f);
    CHECK(mf::tanh_f(1e-20f) == 1e-20f);
    CHECK(mf::gelu_grad_f(0.0f) == 0.5f);
    CHECK(mf::gelu_grad_f(20.0f) == 1.0f);
    // lane::rint: nearest even, sign kept
    CHECK(mf::lane::rint(2.5f) == 2.0f);
    CHECK(mf::lane::rint(3.5f) == 4.0f);
    CHECK(mf::lane::rint(-2.5f) == -2.0f);
    CHECK(std::signbit(mf::lane::rint(-0.25f)));
}

TEST_CASE("mathf: double log, exp, sin/cos against long double") {
    uint64_t s = 0x9E3779B97F4A7C15ull;
    auto next = [&] {
        s ^= s << 13, s ^= s >> 7, s ^= s << 17;
        return s;
    };
    auto unit = [&] { return (double)(next() >> 11) * 0x1p-53; };
    double wl = 0, we = 0, ws = 0, wc = 0, w2 = 0, wcr = 0;
    const long double pio2 = 1.5707963267948966192313216916397514L;
    for (int i = 0; i < 50000; i++) {
        const double u = std::ldexp(unit() + 0x1p-60, -(int)(next() % 60));  // (0, 1), many octaves
        wl = std::fmax(wl, std::fabs(mf::log_d(u) - logl(u)) / ulp_d(logl(u)));
        const double big = (unit() * 2 - 1) * 1e6;
        wl = std::fmax(wl, std::fabs(mf::log_d(std::fabs(big)) - logl(std::fabs(big))) / ulp_d(logl(std::fabs(big))));
        const double x = (unit() * 2 - 1) * 700;
        we = std::fmax(we, std::fabs(mf::exp_d(x) - expl(x)) / ulp_d(expl(x)));
        const double a = (unit() * 2 - 1) * 1000;
        double sd, cd;
        mf::sincos_d(a, &sd, &cd);
        ws = std::fmax(ws, std::fabs(sd - sinl(a)) / ulp_d(sinl(a)));
        wc = std::fmax(wc, std::fabs(cd - cosl(a)) / ulp_d(cosl(a)));
        // sin, cos of 2 pi v: the reference reduces v exactly too (quadrant j, f in [-1/2, 1/2]).
        const double v = unit(), t = 4 * v, j = std::nearbyint(t), f = t - j;
        const long double th = (long double)f * pio2;
        const int q = (int)j & 3;
        const long double rs = q == 0 ? sinl(th) : q == 1 ? cosl(th) : q == 2 ? -sinl(th) : -cosl(th);
        const long double rc = q == 0 ? cosl(th) : q == 1 ? -sinl(th) : q == 2 ? -cosl(th) : sinl(th);
        mf::sincos_2pi_d(v, &sd, &cd);
        w2 = std::fmax(w2, std::fmax(std::fabs(sd - rs) / ulp_d(rs), std::fabs(cd - rc) / ulp_d(rc)));
        const double y = unit() * 3.2;
        wcr = std::fmax(wcr, std::fabs(mf::cos_cr(y) - cosl(y)) / ulp_d(cosl(y)));
    }
    MESSAGE("max ulp: log " << wl << ", exp " << we << ", sin " << ws << ", cos " << wc << ", sincos 2 pi u " << w2
                            << ", cos_cr " << wcr);
    CHECK(wl <= 1.0);
    CHECK(we <= 1.0);
    CHECK(ws <= 2.0);
    CHECK(wc <= 2.0);
    CHECK(w2 <= 2.0);
    CHECK(wcr <= 0.5 + 1.0 / 1024);  // correctly rounded, up to the long double reference's own error
    // special values
    CHECK(mf::log_d(1.0) == 0.0);
    CHECK(mf::log_d(0.0) == -std::numeric_limits<double>::infinity());
    CHECK(std::isnan(mf::log_d(-1.0)));
    CHECK(mf::log_d(0x1p-1074) == doctest::Approx(-744.44007192138126));
    CHECK(mf::exp_d(0.0) == 1.0);
    CHECK(mf::exp_d(800.0) == std::numeric_limits<double>::infinity());
    CHECK(mf::exp_d(-800.0) == 0.0);
    CHECK(mf::exp_d(-740.0) == doctest::Approx(4.2e-322).epsilon(0.02));
    CHECK(mf::cos_cr(0.0) == 1.0);
    double sd, cd;
    mf::sincos_2pi_d(0.25, &sd, &cd);
    CHECK(sd == 1.0);
    CHECK(cd == 0.0);
    mf::sincos_2pi_d(0.5, &sd, &cd);
    CHECK(cd == -1.0);
    mf::sincos_d(std::numeric_limits<double>::infinity(), &sd, &cd);
    CHECK(std::isnan(sd));
    float sf, cf;
    mf::sincos_f(0.0f, &sf, &cf);
    CHECK(sf == 0.0f);
    CHECK(cf == 1.0f);
}

// Values every target must reproduce bit for bit (recorded on x86-64; test-aarch64
// runs them under qemu): the Gaussian noise, the schedule's float coefficients
// and a sweep of the float functions.
TEST_CASE("determinism: noise, schedule and float functions have the recorded bits") {
    std::vector<float> z(1 << 16);
    multiact::rng_normal(10, 0, 0, (int64_t)z.size(), z.data());
    const uint64_t h_noise = fnv1a(z.data(), z.size() * sizeof(float));
    multiact::schedule s;
    multiact_error err{};
    REQUIRE(multiact::schedule_cosine(50, &s, &err) == MULTIACT_OK);
    std::vector<float> c;
    for (int t = 0; t < 50; t++) {
        const multiact::step_coefs k = multiact::schedule_step(s, t);
        c.push_back(k.coef1);
        c.push_back(k.coef2);
        c.push_back(k.sigma);
    }
    const uint64_t h_sched = fnv1a(c.data(), c.size() * sizeof(float));
    std::vector<float> f;
    for (int i = 0; i < 20000; i++) {
        const float x = -20.0f + 40.0f * (float)i / 20000.0f;
        float sv, cv;
        mf::sincos_f(x * 10.0f, &sv, &cv);
        for (float v : {mf::exp_f(x * 4.0f), mf::gelu_f(x), mf::silu_f(x), mf::tanh_f(x), mf::gelu_grad_f(x), sv, cv})
            f.push_back(v);
    }
    const uint64_t h_f = fnv1a(f.data(), f.size() * sizeof(float));
    std::printf("[determinism] fnv1a noise %016llx schedule %016llx functions %016llx\n", (unsigned long long)h_noise,
                (unsigned long long)h_sched, (unsigned long long)h_f);
    CHECK(h_noise == 0x52f6949c84741327ull);
    CHECK(h_sched == 0xf09cd645de061ab5ull);
    CHECK(h_f == 0xb32283e586af7ab0ull);
}
