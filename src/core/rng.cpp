// rng.cpp — Philox4x32-10 and the Box–Muller transform described in rng.h;
// log and sin/cos are the library's own (core/mathf.h), identical on every target.
#include "core/rng.h"

#include <cmath>

#include "core/mathf.h"

namespace multiact {

namespace {
constexpr uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;  // Philox multipliers
constexpr uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;  // Weyl key increments
constexpr uint32_t kNormalTag = 0x4d41524eu, kUniformTag = 0x4d415255u;

inline double unit_open(uint32_t w) { return ((double)w + 0.5) * (1.0 / 4294967296.0); }
}  // namespace

void philox4x32_10(const uint32_t ctr[4], const uint32_t key[2], uint32_t out[4]) {
    uint32_t c0 = ctr[0], c1 = ctr[1], c2 = ctr[2], c3 = ctr[3];
    uint32_t k0 = key[0], k1 = key[1];
    for (int r = 0; r < 10; r++) {
        if (r > 0) { k0 += kW0; k1 += kW1; }
        const uint64_t p0 = (uint64_t)kM0 * c0, p1 = (uint64_t)kM1 * c2;
        const uint32_t hi0 = (uint32_t)(p0 >> 32), lo0 = (uint32_t)p0;
        const uint32_t hi1 = (uint32_t)(p1 >> 32), lo1 = (uint32_t)p1;
        c0 = hi1 ^ c1 ^ k0;
        c1 = lo1;
        c2 = hi0 ^ c3 ^ k1;
        c3 = lo0;
    }
    out[0] = c0; out[1] = c1; out[2] = c2; out[3] = c3;
}

void rng_normal(uint64_t seed, uint32_t draw, int64_t first, int64_t n, float* out) {
    const uint32_t key[2] = {(uint32_t)seed, (uint32_t)(seed >> 32)};
    int64_t i = first;
    const int64_t end = first + n;
    while (i < end) {
        const int64_t b = i / 4;
        const uint32_t ctr[4] = {(uint32_t)b, draw, kNormalTag, (uint32_t)(b >> 32)};
        uint32_t w[4];
        philox4x32_10(ctr, key, w);
        float z[4];
        for (int pair = 0; pair < 2; pair++) {
            const double r = std::sqrt(-2.0 * mathf::log_d(unit_open(w[2 * pair])));
            double s, c;  // of a = 2 pi u
            mathf::sincos_2pi_d(unit_open(w[2 * pair + 1]), &s, &c);
            z[2 * pair] = (float)(r * c);
            z[2 * pair + 1] = (float)(r * s);
        }
        for (int64_t j = i - 4 * b; j < 4 && i < end; j++, i++) out[i - first] = z[j];
    }
}

void rng_normal_par(pool* p, uint64_t seed, uint32_t draw, int64_t n, float* out) {
    auto job = [&](int ith, int nth) {
        int64_t b, e;
        split_range(n, ith, nth, &b, &e, 4);
        if (e > b) rng_normal(seed, draw, b, e - b, out + b);
    };
    pool_for(p, job);
}

uint32_t rng_u32(uint64_t seed, uint32_t draw, uint64_t i) {
    const uint32_t key[2] = {(uint32_t)seed, (uint32_t)(seed >> 32)};
    const uint64_t b = i / 4;
    const uint32_t ctr[4] = {(uint32_t)b, draw, kUniformTag, (uint32_t)(b >> 32)};
    uint32_t w[4];
    philox4x32_10(ctr, key, w);
    return w[i % 4];
}

}  // namespace multiact
