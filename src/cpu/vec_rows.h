// vec_rows.h — the SIMD row kernels (softmax, layer norm, gelu, silu, the
// conv1d tile) and dot_f32, written once over a vector traits type V (vec.h)
// and instantiated by each isa_<isa>.cpp. Include only from those files.
#pragma once

#include "cpu/isa.h"
#include "cpu/vec.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace multiact {
namespace vec {

// e^x: Cody-Waite reduction x = n ln2 + r, |r| <= ln2/2, then a degree-6
// polynomial fitted for relative error 2e-9 on that interval (about 1 ulp in
// float). 0 below -87.3365 (no subnormals), +inf above 88.7228; exact to
// float precision on [-87.3365, 88]; 88..88.72 saturates at e^88.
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

// Exact GELU 0.5 x (1 + erf(x / sqrt 2)). With z = x / sqrt 2:
//   |z| < 0.875: erf(z) = z P(z^2), P fitted for relative error 1e-8;
//   otherwise E = erfc(|z|) = exp(-z^2) Q(1 / (1 + |z|/2)), Q fitted on
//   [0.875, 9.5] (relative 1e-8; about 3e-7 after float rounding), and
//   gelu = 0.5 x (2 - E) for x >= 0, 0.5 x E for x < 0 (no cancellation).
template <class V> inline typename V::f gelu(typename V::f x) {
    using f = typename V::f;
    const f half = V::set1(0.5f), one = V::set1(1.0f);
    const f z = V::mul(x, V::set1(0.70710678118654752f));
    const f az = V::abs(z);
    const f z2 = V::mul(z, z);
    f p = V::set1(-6.235148378e-04f);
    p = V::fma(p, z2, V::set1(5.038736103e-03f));
    p = V::fma(p, z2, V::set1(-2.679630374e-02f));
    p = V::fma(p, z2, V::set1(1.128260819e-01f));
    p = V::fma(p, z2, V::set1(-3.761256915e-01f));
    p = V::fma(p, z2, V::set1(1.128379163e+00f));
    const f small = V::mul(V::mul(half, x), V::fma(z, p, one));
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
    const f E = V::mul(exp<V>(V::sub(V::zero(), z2)), q);
    const f big = V::mul(V::mul(half, x), V::sel(V::ge(x, V::zero()), V::sub(V::set1(2.0f), E), E));
    return V::sel(V::lt(az, V::set1(0.875f)), small, big);
}

// x * sigmoid(x) = x / (1 + e^-x).
template <class V> inline typename V::f silu(typename V::f x) {
    return V::div(x, V::add(V::set1(1.0f), exp<V>(V::sub(V::zero(), x))));
}

template <class V, typename V::f (*F)(typename V::f)> inline void map(float* x, int64_t n) {
    int64_t i = 0;
    for (; i + V::W <= n; i += V::W) V::store(x + i, F(V::load(x + i)));
    if (i < n) V::store_n(x + i, F(V::load_n(x + i, (int)(n - i))), (int)(n - i));
}
template <class V> void gelu_row(float* x, int64_t n) { map<V, gelu<V>>(x, n); }
template <class V> void silu_row(float* x, int64_t n) { map<V, silu<V>>(x, n); }

// Same steps as the scalar oracle: scaled/masked values and their max, then
// e^(v - max) and the sum (lane sums, then hsum), then one multiply by 1/sum.
template <class V> void softmax_row(float* x, int64_t n, float scale, const uint8_t* mask) {
    using f = typename V::f;
    const f ninf = V::set1(-std::numeric_limits<float>::infinity());
    const f sc = V::set1(scale);
    f vmax = ninf;
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = n - i < V::W ? (int)(n - i) : V::W;
        f v = V::mul(w == V::W ? V::load(x + i) : V::load_n(x + i, w), sc);
        if (mask) {
            uint8_t mb[V::W] = {};
            std::memcpy(mb, mask + i, (size_t)w);
            v = V::sel(V::keys(mb), ninf, v);
        }
        v = V::sel(V::first_n(w), v, ninf);
        vmax = V::max(vmax, v);
        if (w == V::W) V::store(x + i, v); else V::store_n(x + i, v, w);
    }
    const float mx = V::hmax(vmax);
    if (!(mx > -std::numeric_limits<float>::infinity())) {
        for (int64_t i = 0; i < n; i++) x[i] = 0.0f;
        return;
    }
    const f vm = V::set1(mx);
    f vs = V::zero();
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = n - i < V::W ? (int)(n - i) : V::W;
        if (w == V::W) {
            const f e = exp<V>(V::sub(V::load(x + i), vm));
            V::store(x + i, e);
            vs = V::add(vs, e);
        } else {
            const f e = V::sel(V::first_n(w), exp<V>(V::sub(V::load_n(x + i, w), vm)), V::zero());
            V::store_n(x + i, e, w);
            vs = V::add(vs, e);
        }
    }
    const f inv = V::set1(1.0f / V::hsum(vs));
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = n - i < V::W ? (int)(n - i) : V::W;
        if (w == V::W) V::store(x + i, V::mul(V::load(x + i), inv));
        else V::store_n(x + i, V::mul(V::load_n(x + i, w), inv), w);
    }
}

// Two-pass mean and biased variance; lane sums reduced by hsum in a fixed order.
template <class V> void layer_norm_row(const float* x, int64_t n, const float* gamma, const float* beta, float eps,
                                       float* y) {
    using f = typename V::f;
    f s = V::zero();
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = n - i < V::W ? (int)(n - i) : V::W;
        s = V::add(s, w == V::W ? V::load(x + i) : V::load_n(x + i, w));
    }
    const float mean = V::hsum(s) / (float)n;
    const f vmean = V::set1(mean);
    f q = V::zero();
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = n - i < V::W ? (int)(n - i) : V::W;
        f d = V::sub(w == V::W ? V::load(x + i) : V::load_n(x + i, w), vmean);
        if (w < V::W) d = V::sel(V::first_n(w), d, V::zero());
        q = V::fma(d, d, q);
    }
    const f rstd = V::set1(1.0f / std::sqrt(V::hsum(q) / (float)n + eps));
    const f one = V::set1(1.0f);
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = n - i < V::W ? (int)(n - i) : V::W;
        const bool full = w == V::W;
        const f xv = full ? V::load(x + i) : V::load_n(x + i, w);
        const f g = gamma ? (full ? V::load(gamma + i) : V::load_n(gamma + i, w)) : one;
        const f b = beta ? (full ? V::load(beta + i) : V::load_n(beta + i, w)) : V::zero();
        const f t = V::fma(V::mul(V::sub(xv, vmean), rstd), g, b);
        if (full) V::store(y + i, t); else V::store_n(y + i, t, w);
    }
}

// conv1d tile (see backend::conv_tile): NT output steps x isa::CONV_OB channels held in
// registers; each lane sums k then i with fma.
template <class V, int NT> inline void conv_tile_n(const float* Wp, int64_t nk, int64_t cc, const float* const* xr,
                                                   float* acc) {
    using f = typename V::f;
    constexpr int NV = isa::CONV_OB / V::W;
    f a[NT][NV];
#pragma GCC unroll 8
    for (int t = 0; t < NT; t++)
        for (int v = 0; v < NV; v++) a[t][v] = V::zero();
    for (int64_t k = 0; k < nk; k++) {
        const float* w = Wp + k * cc * isa::CONV_OB;
        const float* xs[NT];
#pragma GCC unroll 8
        for (int t = 0; t < NT; t++) xs[t] = xr[t * nk + k];
        for (int64_t i = 0; i < cc; i++) {
            f wv[NV];
#pragma GCC unroll 8
            for (int v = 0; v < NV; v++) wv[v] = V::load(w + i * isa::CONV_OB + v * V::W);
#pragma GCC unroll 8
            for (int t = 0; t < NT; t++) {
                const f xb = V::set1(xs[t][i]);
#pragma GCC unroll 8
                for (int v = 0; v < NV; v++) a[t][v] = V::fma(wv[v], xb, a[t][v]);
            }
        }
    }
    for (int t = 0; t < NT; t++)
        for (int v = 0; v < NV; v++) V::store(acc + t * isa::CONV_OB + v * V::W, a[t][v]);
}

template <class V> void conv_tile(const float* Wp, int64_t nk, int64_t cc, const float* const* xr, int nt,
                                  float* acc) {
    static_assert(isa::CONV_OB % V::W == 0 && isa::CONV_TB == 4, "tile shape");
    switch (nt) {
        case 4: conv_tile_n<V, 4>(Wp, nk, cc, xr, acc); break;
        case 3: conv_tile_n<V, 3>(Wp, nk, cc, xr, acc); break;
        case 2: conv_tile_n<V, 2>(Wp, nk, cc, xr, acc); break;
        default: conv_tile_n<V, 1>(Wp, nk, cc, xr, acc); break;
    }
}

}  // namespace vec
}  // namespace multiact
