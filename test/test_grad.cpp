// test_grad.cpp — every backward rule of the guidance tape against central
// finite differences of the same forward, on small shapes with tails.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <random>
#include <vector>

#include "core/arena.h"
#include "guide/grad.h"

namespace {

struct fixture {
    multiact::arena a;
    std::mt19937 rng{1234};
    fixture() {
        multiact_error err{};
        REQUIRE(multiact::arena_init(&a, 64u << 20, &err) == MULTIACT_OK);
    }
    ~fixture() { multiact::arena_free(&a); }
    std::vector<float> randv(size_t n, float s = 1.0f) {
        std::normal_distribution<float> d(0.0f, s);
        std::vector<float> v(n);
        for (auto& x : v) x = d(rng);
        return v;
    }
};

// Builds a graph from x with `build`, reduces it with weights w (L = Σ w ⊙ y),
// and compares dL/dx from the tape with central differences.
double check_grad(fixture& F, std::vector<float> x, int64_t rows, int64_t cols,
                  const std::function<multiact::gvar*(multiact::tape&, multiact::gvar*)>& build) {
    multiact::tape T;
    F.a.reset();
    T.reset(&F.a, nullptr);
    multiact::gvar* xv = T.input(x.data(), rows, cols, cols, true);
    multiact::gvar* y = build(T, xv);
    REQUIRE(T.ok());
    REQUIRE(y != nullptr);
    std::vector<float> w = F.randv((size_t)(y->rows * y->cols));
    T.backward(y, w.data());
    REQUIRE(T.ok());
    std::vector<float> g(xv->grad, xv->grad + rows * cols);

    auto loss = [&](std::vector<float>& xs) {
        multiact::tape T2;
        F.a.reset();
        T2.reset(&F.a, nullptr);
        multiact::gvar* y2 = build(T2, T2.input(xs.data(), rows, cols, cols, false));
        double L = 0;
        for (int64_t r = 0; r < y2->rows; r++)
            for (int64_t c = 0; c < y2->cols; c++) L += (double)w[r * y2->cols + c] * y2->val[r * y2->ld + c];
        return L;
    };
    double worst = 0, scale = 1e-3;
    for (float v : g) scale = std::fmax(scale, std::fabs(v));
    const float eps = 1e-2f;
    for (size_t i = 0; i < x.size(); i++) {
        const float keep = x[i];
        x[i] = keep + eps;
        const double lp = loss(x);
        x[i] = keep - eps;
        const double lm = loss(x);
        x[i] = keep;
        const double num = (lp - lm) / (2.0 * eps);
        worst = std::fmax(worst, std::fabs(num - g[i]) / scale);
    }
    return worst;
}

}  // namespace

TEST_CASE("grad: linear (f32 and q8_0 weights), add, add_const") {
    fixture F;
    const int64_t N = 5, K = 37, O = 64;  // K odd: SIMD tails; O multiple of 32 for q8_0 rows of K? (q8 needs K%32)
    std::vector<float> W = F.randv((size_t)(O * K), 0.3f), b = F.randv((size_t)O);
    multiact::weight w{multiact::TYPE_F32, O, K, W.data()};
    std::vector<float> C = F.randv((size_t)(N * O));
    double e = check_grad(F, F.randv((size_t)(N * K)), N, K, [&](multiact::tape& T, multiact::gvar* x) {
        multiact::gvar* y = T.linear(x, w, b.data());
        y = T.add_const(y, C.data(), O);
        return T.add(y, y);
    });
    CHECK(e < 2e-3);

    const int64_t K8 = 64;
    std::vector<float> W8 = F.randv((size_t)(O * K8), 0.3f);
    std::vector<multiact::block_q8_0> q((size_t)(O * K8 / 32));
    for (int64_t r = 0; r < O; r++) multiact::quantize_row_q8_0_ref(W8.data() + r * K8, q.data() + r * K8 / 32, K8);
    multiact::weight wq{multiact::TYPE_Q8_0, O, K8, q.data()};
    // q8_0 forward quantizes activations: compare the backward (which uses the
    // dequantized weights) with differences of the same weights in f32.
    std::vector<float> deq((size_t)(O * K8));
    for (int64_t r = 0; r < O; r++) multiact::dequantize_row_q8_0(q.data() + r * K8 / 32, deq.data() + r * K8, K8);
    multiact::weight wd{multiact::TYPE_F32, O, K8, deq.data()};
    std::vector<float> x = F.randv((size_t)(N * K8));
    std::vector<float> dy = F.randv((size_t)(N * O)), dx1((size_t)(N * K8), 0.0f), dx2((size_t)(N * K8), 0.0f);
    std::vector<float> scratch((size_t)(multiact::LINBW_TILE * K8));
    multiact::linear_backward_input(nullptr, wq, dy.data(), O, N, dx1.data(), K8, false, scratch.data());
    multiact::linear_backward_input(nullptr, wd, dy.data(), O, N, dx2.data(), K8, false, nullptr);
    for (size_t i = 0; i < dx1.size(); i++) REQUIRE(dx1[i] == doctest::Approx(dx2[i]).epsilon(1e-5));
    // Hand check of one element: dx[m,k] = Σ_r dy[m,r] W[r,k].
    double ref = 0;
    for (int64_t r = 0; r < O; r++) ref += (double)dy[2 * O + r] * deq[r * K8 + 7];
    CHECK(dx2[2 * K8 + 7] == doctest::Approx(ref).epsilon(1e-5));
}

TEST_CASE("grad: layer norm and gelu") {
    fixture F;
    const int64_t N = 3, C = 33;
    std::vector<float> g = F.randv((size_t)C), b = F.randv((size_t)C);
    for (auto& v : g) v += 1.0f;
    CHECK(check_grad(F, F.randv((size_t)(N * C)), N, C,
                     [&](multiact::tape& T, multiact::gvar* x) { return T.layer_norm(x, g.data(), b.data(), 1e-5f); }) < 3e-3);
    CHECK(check_grad(F, F.randv((size_t)(N * C), 2.0f), N, C, [&](multiact::tape& T, multiact::gvar* x) { return T.gelu(x); }) <
          2e-3);
}

TEST_CASE("grad: self-attention (Q, K, V from one packed projection) and cross-attention probabilities") {
    fixture F;
    const int64_t N = 7, H = 2, d = 3, D = H * d;
    std::vector<float> Wqkv = F.randv((size_t)(3 * D * D), 0.5f);
    multiact::weight w{multiact::TYPE_F32, 3 * D, D, Wqkv.data()};
    std::vector<uint8_t> no_mask((size_t)N, 0);
    double e = check_grad(F, F.randv((size_t)(N * D)), N, D, [&](multiact::tape& T, multiact::gvar* x) {
        multiact::gvar* qkv = T.linear(x, w, nullptr);
        multiact::attn_args a;
        a.n_heads = (int)H;
        a.head_dim = (int)d;
        a.scale = 1.0f / std::sqrt((float)d);
        a.kv = qkv;
        a.q_col = 0;
        a.k_col = D;
        a.v_col = 2 * D;
        a.n_keys = N;
        a.key_mask = no_mask.data();
        return T.attention(qkv, a);
    });
    CHECK(e < 3e-3);

    // Cross-attention: constant memory K/V with one padded key.
    const int64_t S = 5;
    std::vector<float> Km = F.randv((size_t)(S * D)), Vm = F.randv((size_t)(S * D));
    std::vector<uint8_t> mask = {0, 0, 0, 0, 1};
    auto cross = [&](bool probs) {
        return [&, probs](multiact::tape& T, multiact::gvar* x) {
            multiact::attn_args a;
            a.n_heads = (int)H;
            a.head_dim = (int)d;
            a.scale = 1.0f / std::sqrt((float)d);
            a.k_const = Km.data();
            a.v_const = Vm.data();
            a.ld_const = D;
            a.n_keys = S;
            a.key_mask = mask.data();
            return probs ? T.attn_probs(x, a) : T.attention(x, a);
        };
    };
    CHECK(check_grad(F, F.randv((size_t)(N * D)), N, D, cross(true)) < 3e-3);
    CHECK(check_grad(F, F.randv((size_t)(N * D)), N, D, cross(false)) < 3e-3);
    // Probabilities exposed by attention(): a gradient on them alone flows back.
    CHECK(check_grad(F, F.randv((size_t)(N * D)), N, D, [&](multiact::tape& T, multiact::gvar* x) {
              multiact::attn_args a;
              a.n_heads = (int)H;
              a.head_dim = (int)d;
              a.scale = 0.7f;
              a.k_const = Km.data();
              a.v_const = Vm.data();
              a.ld_const = D;
              a.n_keys = S;
              a.key_mask = mask.data();
              multiact::gvar* pv = nullptr;
              T.attention(T.linear(x, w, nullptr), a, &pv);  // q = first D columns of x·Wᵀ
              return pv;
          }) < 3e-3);
}

TEST_CASE("grad: a decoder-layer chain reports arena exhaustion instead of failing silently") {
    multiact::arena small;
    multiact_error err{};
    REQUIRE(multiact::arena_init(&small, 4096, &err) == MULTIACT_OK);
    multiact::tape T;
    T.reset(&small, nullptr);
    std::vector<float> x(64 * 64, 0.5f);
    multiact::gvar* v = T.input(x.data(), 64, 64, 64, true);
    for (int i = 0; i < 4 && v; i++) v = T.gelu(v);
    CHECK_FALSE(T.ok());
    multiact::arena_free(&small);
}

// A post-norm residual chain, h' = LN(h + W2 gelu(W1 h)), built with or without drop():
// dropping spent values and recycling spent gradients changes no bit of dL/dx
// and lowers the arena's high-water mark.
TEST_CASE("grad: dropped values and recycled gradients give the same gradient in less memory") {
    fixture F;
    const int64_t N = 9, D = 24, FF = 40;
    std::vector<float> W1 = F.randv((size_t)(FF * D), 0.3f), W2 = F.randv((size_t)(D * FF), 0.3f);
    std::vector<float> gam = F.randv((size_t)D, 0.1f), bet = F.randv((size_t)D, 0.1f);
    for (auto& v : gam) v += 1.0f;
    multiact::weight w1{multiact::TYPE_F32, FF, D, W1.data()}, w2{multiact::TYPE_F32, D, FF, W2.data()};
    auto build = [&](bool drops) {
        return [&, drops](multiact::tape& T, multiact::gvar* x) {
            multiact::gvar* h = T.linear(x, w2, nullptr);  // [N, D] from x [N, FF]
            for (int l = 0; l < 3; l++) {
                multiact::gvar* u = T.linear(h, w1, nullptr);
                multiact::gvar* g = T.gelu(u);
                multiact::gvar* a = T.linear(g, w2, nullptr);
                if (drops) T.drop(g);
                multiact::gvar* r = T.add(h, a);
                if (drops) { T.drop(a); T.drop(h); T.drop(u); }  // u: GELU reads it, so it stays
                if (drops) CHECK(u->val != nullptr);
                h = T.layer_norm(r, gam.data(), bet.data(), 1e-5f);
            }
            return h;
        };
    };
    std::vector<float> x = F.randv((size_t)(N * FF)), w = F.randv((size_t)(N * D));
    std::vector<float> grads[2];
    size_t peaks[2] = {};
    for (int drops = 0; drops < 2; drops++) {
        multiact::tape T;
        F.a.reset();
        F.a.peak = 0;
        T.reset(&F.a, nullptr);
        multiact::gvar* xv = T.input(x.data(), N, FF, FF, true);
        multiact::gvar* y = build(drops != 0)(T, xv);
        T.backward(y, w.data());
        REQUIRE(T.ok());
        grads[drops].assign(xv->grad, xv->grad + N * FF);
        peaks[drops] = F.a.peak;
    }
    CHECK(std::memcmp(grads[0].data(), grads[1].data(), grads[0].size() * sizeof(float)) == 0);
    CHECK(peaks[1] < peaks[0]);
    MESSAGE("arena high-water: " << peaks[0] << " bytes kept, " << peaks[1] << " with drops");
    CHECK(check_grad(F, x, N, FF, build(true)) < 3e-3);

    // An op on a dropped value fails the tape rather than read freed memory.
    multiact::tape T;
    F.a.reset();
    T.reset(&F.a, nullptr);
    multiact::gvar* xv = T.input(x.data(), N, FF, FF, true);
    multiact::gvar* h = T.linear(xv, w2, nullptr);
    T.drop(h);
    CHECK(h->val == nullptr);
    CHECK(T.linear(h, w1, nullptr) == nullptr);
    CHECK_FALSE(T.ok());
}
