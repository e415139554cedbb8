// vec_rows.h — the SIMD row kernels (softmax, layer norm, gelu, silu, the
// conv1d tile) and dot_f32, written once over a vector traits type V (vec.h)
// and instantiated by each isa_<isa>.cpp. Include only from those files.
// They follow the canonical row arithmetic of isa.h exactly, so they equal the
// scalar oracles (isa_scalar.cpp) bit for bit; the elementwise functions are
// mathf.h's, the same text as the scalar ones.
#pragma once

#include "cpu/isa.h"
#include "core/mathf.h"
#include "cpu/vec.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace multiact {
namespace vec {

// The canonical row arithmetic (isa.h): a reduction over a row keeps
// isa::ROW_LANES = 16 partial results, element k in lane k mod 16, whatever
// V::W is; V holds them as NV vectors (vector v = lanes v W .. v W + W - 1).
// fold() then combines lane j with j + 8, j + 4, j + 2, j + 1.
template <class V> struct lanes16 {
    using f = typename V::f;
    static constexpr int NV = isa::ROW_LANES / V::W;
    static_assert(NV * V::W == isa::ROW_LANES, "16 lanes");
    MULTIACT_INLINE static float sum(f* a) {
        for (int h = NV / 2; h >= 1; h /= 2)
            for (int v = 0; v < h; v++) a[v] = V::add(a[v], a[v + h]);
        return V::hsum(a[0]);
    }
    MULTIACT_INLINE static float max(f* a) {
        for (int h = NV / 2; h >= 1; h /= 2)
            for (int v = 0; v < h; v++) a[v] = V::max(a[v], a[v + h]);
        return V::hmax(a[0]);
    }
    // Lanes [i, i + W) of a row of n: count (0..W), loaded with zeros past n.
    MULTIACT_INLINE static int count(int64_t i, int64_t n) { return n - i >= V::W ? V::W : n - i > 0 ? (int)(n - i) : 0; }
    MULTIACT_INLINE static f get(const float* p, int w) { return w == V::W ? V::load(p) : V::load_n(p, w); }
    MULTIACT_INLINE static void put(float* p, f a, int w) {
        if (w == V::W) V::store(p, a); else V::store_n(p, a, w);
    }
};

template <class V, typename V::f (*F)(typename V::f)> inline void map(float* x, int64_t n) {
    int64_t i = 0;
    for (; i + V::W <= n; i += V::W) V::store(x + i, F(V::load(x + i)));
    if (i < n) V::store_n(x + i, F(V::load_n(x + i, (int)(n - i))), (int)(n - i));
}
template <class V> void gelu_row(float* x, int64_t n) { map<V, mathf::gelu<V>>(x, n); }
template <class V> void silu_row(float* x, int64_t n) { map<V, mathf::silu<V>>(x, n); }

template <class V> void gelu_backward_row(const float* x, const float* dy, float* dx, int64_t n) {
    int64_t i = 0;
    for (; i + V::W <= n; i += V::W)
        V::store(dx + i, V::add(V::load(dx + i), V::mul(V::load(dy + i), mathf::gelu_grad<V>(V::load(x + i)))));
    if (i < n) {
        const int w = (int)(n - i);
        V::store_n(dx + i, V::add(V::load_n(dx + i, w), V::mul(V::load_n(dy + i, w), mathf::gelu_grad<V>(V::load_n(x + i, w)))), w);
    }
}

// v_k = masked ? -inf : x_k scale; m = max over 16 lanes; all -inf: zeros;
// e_k = exp(v_k - m); s = sum over 16 lanes; x_k = e_k (1 / s).
template <class V> void softmax_row(float* x, int64_t n, float scale, const uint8_t* mask) {
    using L = lanes16<V>;
    using f = typename V::f;
    constexpr int NV = L::NV;
    const f ninf = V::set1(-std::numeric_limits<float>::infinity());
    const f sc = V::set1(scale);
    f vm[NV];
    for (int v = 0; v < NV; v++) vm[v] = ninf;
    for (int64_t i0 = 0; i0 < n; i0 += isa::ROW_LANES)
        for (int v = 0; v < NV; v++) {
            const int64_t i = i0 + v * V::W;
            const int w = L::count(i, n);
            if (w == 0) break;
            f t = V::mul(L::get(x + i, w), sc);
            if (mask) {
                uint8_t mb[V::W] = {};
                std::memcpy(mb, mask + i, (size_t)w);
                t = V::sel(V::keys(mb), ninf, t);
            }
            if (w < V::W) t = V::sel(V::first_n(w), t, ninf);
            vm[v] = V::max(vm[v], t);
            L::put(x + i, t, w);
        }
    const float mx = L::max(vm);
    if (!(mx > -std::numeric_limits<float>::infinity())) {
        for (int64_t i = 0; i < n; i++) x[i] = 0.0f;
        return;
    }
    const f m = V::set1(mx);
    f vs[NV];
    for (int v = 0; v < NV; v++) vs[v] = V::zero();
    for (int64_t i0 = 0; i0 < n; i0 += isa::ROW_LANES)
        for (int v = 0; v < NV; v++) {
            const int64_t i = i0 + v * V::W;
            const int w = L::count(i, n);
            if (w == 0) break;
            f e = mathf::exp<V>(V::sub(L::get(x + i, w), m));
            if (w < V::W) e = V::sel(V::first_n(w), e, V::zero());
            vs[v] = V::add(vs[v], e);
            L::put(x + i, e, w);
        }
    const f inv = V::set1(1.0f / L::sum(vs));
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = L::count(i, n);
        L::put(x + i, V::mul(L::get(x + i, w), inv), w);
    }
}

// mean = (sum over 16 lanes of x) / n; var = (sum over 16 lanes of fma(d, d, .),
// d = x - mean) / n; r = 1 / sqrt(var + eps), both broadcast.
template <class V> MULTIACT_INLINE void layer_norm_stats(const float* x, int64_t n, float eps, typename V::f* vmean, typename V::f* r) {
    using L = lanes16<V>;
    using f = typename V::f;
    constexpr int NV = L::NV;
    f s[NV], q[NV];
    for (int v = 0; v < NV; v++) s[v] = q[v] = V::zero();
    for (int64_t i0 = 0; i0 < n; i0 += isa::ROW_LANES)
        for (int v = 0; v < NV; v++) {
            const int64_t i = i0 + v * V::W;
            const int w = L::count(i, n);
            if (w == 0) break;
            s[v] = V::add(s[v], L::get(x + i, w));
        }
    const f m = V::set1(L::sum(s) / (float)n);
    *vmean = m;
    for (int64_t i0 = 0; i0 < n; i0 += isa::ROW_LANES)
        for (int v = 0; v < NV; v++) {
            const int64_t i = i0 + v * V::W;
            const int w = L::count(i, n);
            if (w == 0) break;
            f d = V::sub(L::get(x + i, w), m);
            if (w < V::W) d = V::sel(V::first_n(w), d, V::zero());
            q[v] = V::fma(d, d, q[v]);
        }
    *r = V::set1(1.0f / std::sqrt(L::sum(q) / (float)n + eps));
}

// y = fma((x - mean) r, gamma or 1, beta or 0) with layer_norm_stats.
template <class V> void layer_norm_row(const float* x, int64_t n, const float* gamma, const float* beta, float eps,
                                       float* y) {
    using L = lanes16<V>;
    using f = typename V::f;
    f vmean, rstd;
    layer_norm_stats<V>(x, n, eps, &vmean, &rstd);
    const f one = V::set1(1.0f);
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = L::count(i, n);
        const f g = gamma ? L::get(gamma + i, w) : one;
        const f b = beta ? L::get(beta + i, w) : V::zero();
        L::put(y + i, V::fma(V::mul(V::sub(L::get(x + i, w), vmean), rstd), g, b), w);
    }
}

template <class V> void add_row(float* y, const float* x, int64_t n) {
    int64_t i = 0;
    for (; i + V::W <= n; i += V::W) V::store(y + i, V::add(V::load(y + i), V::load(x + i)));
    if (i < n) V::store_n(y + i, V::add(V::load_n(y + i, (int)(n - i)), V::load_n(x + i, (int)(n - i))), (int)(n - i));
}

// The layer norm's backward (isa.h): mean and r as layer_norm_row, g = dy gamma,
// h = (x - mean) r, m1 = sum16(g) / n, m2 = sum16 fma(g, h, .) / n,
// dx += r ((g - m1) - h m2).
template <class V> void layer_norm_backward_row(const float* x, const float* dy, int64_t n, const float* gamma,
                                                float eps, float* dx) {
    using L = lanes16<V>;
    using f = typename V::f;
    constexpr int NV = L::NV;
    f vmean, r;
    layer_norm_stats<V>(x, n, eps, &vmean, &r);
    f a[NV], b[NV];
    for (int v = 0; v < NV; v++) a[v] = b[v] = V::zero();
    for (int64_t i0 = 0; i0 < n; i0 += isa::ROW_LANES)
        for (int v = 0; v < NV; v++) {
            const int64_t i = i0 + v * V::W;
            const int w = L::count(i, n);
            if (w == 0) break;
            const f g = gamma ? V::mul(L::get(dy + i, w), L::get(gamma + i, w)) : L::get(dy + i, w);
            f h = V::mul(V::sub(L::get(x + i, w), vmean), r);
            if (w < V::W) h = V::sel(V::first_n(w), h, V::zero());
            a[v] = V::add(a[v], g);
            b[v] = V::fma(g, h, b[v]);
        }
    const f m1 = V::set1(L::sum(a) / (float)n), m2 = V::set1(L::sum(b) / (float)n);
    for (int64_t i = 0; i < n; i += V::W) {
        const int w = L::count(i, n);
        const f g = gamma ? V::mul(L::get(dy + i, w), L::get(gamma + i, w)) : L::get(dy + i, w);
        const f h = V::mul(V::sub(L::get(x + i, w), vmean), r);
        L::put(dx + i, V::add(L::get(dx + i, w), V::mul(r, V::sub(V::sub(g, m1), V::mul(h, m2)))), w);
    }
}

// sum over 16 lanes of fma(x_k, y_k, .).
template <class V> float dot_f32(int64_t n, const float* x, const float* y) {
    using L = lanes16<V>;
    using f = typename V::f;
    f a[L::NV];
    for (int v = 0; v < L::NV; v++) a[v] = V::zero();
    int64_t i0 = 0;
    for (; i0 + isa::ROW_LANES <= n; i0 += isa::ROW_LANES)
        for (int v = 0; v < L::NV; v++) a[v] = V::fma(V::load(x + i0 + v * V::W), V::load(y + i0 + v * V::W), a[v]);
    for (int v = 0; v < L::NV; v++) {
        const int64_t i = i0 + v * V::W;
        const int w = L::count(i, n);
        if (w == 0) break;
        a[v] = V::fma(L::get(x + i, w), L::get(y + i, w), a[v]);
    }
    return L::sum(a);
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
