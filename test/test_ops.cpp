// test_ops.cpp — the non-GEMM operators against PyTorch fixtures (gen_ops.py),
// every compiled SIMD twin against the scalar oracle, thread-count identity.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "cpu/ops.h"
#include "cpu/isa.h"
#include "test_util.h"

using multiact_test::fixture;
using multiact_test::max_abs_diff;
using multiact_test::must_load_npy;

namespace {

std::vector<float> load(const char* name) { return must_load_npy(fixture(std::string("ops/") + name + ".npy")).f32(); }
std::vector<int64_t> load_i(const char* name) {
    return must_load_npy(fixture(std::string("ops/") + name + ".npy")).i64();
}

using backend = multiact::isa::backend;

// Every usable backend but the scalar one.
std::vector<const backend*> simd_isas() {
    const backend* t[multiact::isa::kMaxBackends];
    const int n = multiact::isa::usable_backends(t);
    return std::vector<const backend*>(t + 1, t + n);
}

std::vector<float> randv(std::mt19937& g, size_t n, float lo, float hi) {
    std::uniform_real_distribution<float> d(lo, hi);
    std::vector<float> v(n);
    for (auto& x : v) x = d(g);
    return v;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Largest |a - b| / max(1, |b|).
double max_rel1(const float* a, const float* b, size_t n) {
    double m = 0;
    for (size_t i = 0; i < n; i++) m = std::fmax(m, std::fabs((double)a[i] - b[i]) / std::fmax(1.0, std::fabs(b[i])));
    return m;
}

const int64_t kSizes[] = {1, 2, 3, 4, 7, 8, 15, 16, 17, 31, 32, 33, 63, 64, 65, 263, 512, 1000, 1023};

bool same_bits(const float* a, const float* b, size_t n) { return std::memcmp(a, b, n * sizeof(float)) == 0; }

}  // namespace

TEST_CASE("ops: layer_norm matches torch F.layer_norm (eps 1e-5 and 1e-12)") {
    const struct { const char* name; float eps; } cases[] = {{"ln_mdm", 1e-5f}, {"ln_bert", 1e-12f}, {"ln_odd", 1e-5f}};
    for (const auto& c : cases) {
        const std::string n = c.name;
        auto x = load((n + "_x").c_str()), g = load((n + "_g").c_str()), b = load((n + "_b").c_str());
        auto ref = load((n + "_y").c_str());
        const int64_t width = (int64_t)g.size(), rows = (int64_t)x.size() / width;
        std::vector<float> ys(x.size()), yd(x.size());
        multiact::layer_norm_scalar(x.data(), rows, width, g.data(), b.data(), c.eps, ys.data());
        multiact::layer_norm(nullptr, x.data(), rows, width, g.data(), b.data(), c.eps, yd.data());
        const double es = max_abs_diff(ys.data(), ref.data(), ref.size());
        const double ed = max_abs_diff(yd.data(), ref.data(), ref.size());
        MESSAGE(n << ": scalar " << es << ", " << std::string(multiact::isa::active().name) << " " << ed);
        CHECK(es <= 1e-5);
        CHECK(ed <= 1e-5);
    }
}

TEST_CASE("ops: masked softmax matches torch softmax(masked_fill(-inf))") {
    for (const char* name : {"sm_a", "sm_b", "sm_c"}) {
        const std::string n = name;
        auto x = load((n + "_x").c_str()), ref = load((n + "_y").c_str());
        auto mi = load_i((n + "_mask").c_str());
        const float scale = load((n + "_scale").c_str())[0];
        const int64_t width = (int64_t)mi.size(), rows = (int64_t)x.size() / width;
        std::vector<uint8_t> mask(mi.begin(), mi.end());
        std::vector<float> ys = x, yd = x;
        multiact::softmax_rows_scalar(ys.data(), rows, width, scale, mask.data());
        multiact::softmax_rows(nullptr, yd.data(), rows, width, scale, mask.data());
        const double es = max_abs_diff(ys.data(), ref.data(), ref.size());
        const double ed = max_abs_diff(yd.data(), ref.data(), ref.size());
        MESSAGE(n << ": scalar " << es << ", " << std::string(multiact::isa::active().name) << " " << ed);
        CHECK(es <= 1e-6);
        CHECK(ed <= 1e-6);
        for (int64_t r = 0; r < rows; r++)
            for (int64_t k = 0; k < width; k++)
                if (mask[k]) {
                    CHECK(ys[r * width + k] == 0.0f);
                    CHECK(yd[r * width + k] == 0.0f);
                }
    }
}

TEST_CASE("ops: softmax edge cases (all masked, -inf scores, one key)") {
    for (const backend* isa : [] { auto v = simd_isas(); v.push_back(&multiact::isa::be_scalar); return v; }()) {
        CAPTURE(isa->name);
        std::vector<float> x = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19};
        std::vector<uint8_t> all(x.size(), 1);
        isa->softmax_row(x.data(), (int64_t)x.size(), 1.0f, all.data());
        for (float v : x) CHECK(v == 0.0f);
        const float ninf = -std::numeric_limits<float>::infinity();
        std::vector<float> y = {ninf, 0.0f, ninf, std::log(3.0f)};  // -> 0, 1/4, 0, 3/4
        isa->softmax_row(y.data(), 4, 1.0f, nullptr);
        CHECK(y[0] == 0.0f);
        CHECK(y[2] == 0.0f);
        CHECK(y[1] == doctest::Approx(0.25).epsilon(1e-6));
        CHECK(y[3] == doctest::Approx(0.75).epsilon(1e-6));
        std::vector<float> z = {ninf, ninf, ninf};
        isa->softmax_row(z.data(), 3, 1.0f, nullptr);
        for (float v : z) CHECK(v == 0.0f);
        float one = -40.0f;
        isa->softmax_row(&one, 1, 0.5f, nullptr);
        CHECK(one == 1.0f);
    }
}

TEST_CASE("ops: gelu (erf), silu, leaky_relu match torch") {
    auto x = load("act_x");
    const auto n = (int64_t)x.size();
    auto gref = load("gelu_y"), sref = load("silu_y"), lref = load("lrelu_y");
    std::vector<float> gs = x, gd = x, sd = x, ld = x;
    multiact::gelu_scalar(gs.data(), n);
    multiact::gelu(gd.data(), n);
    multiact::silu(sd.data(), n);
    multiact::leaky_relu(ld.data(), n, 0.2f);
    MESSAGE("gelu: scalar abs " << max_abs_diff(gs.data(), gref.data(), n) << ", " << std::string(multiact::isa::active().name)
                                << " abs " << max_abs_diff(gd.data(), gref.data(), n) << " rel1 "
                                << max_rel1(gd.data(), gref.data(), n));
    MESSAGE("silu: abs " << max_abs_diff(sd.data(), sref.data(), n) << " rel1 " << max_rel1(sd.data(), sref.data(), n));
    CHECK(max_rel1(gs.data(), gref.data(), n) <= 1e-6);
    CHECK(max_rel1(gd.data(), gref.data(), n) <= 1e-6);
    CHECK(max_rel1(sd.data(), sref.data(), n) <= 1e-6);
    CHECK(max_abs_diff(ld.data(), lref.data(), n) == 0.0);
    for (const backend* isa : simd_isas()) {
        std::vector<float> g2 = x, s2 = x;
        isa->gelu(g2.data(), n);
        isa->silu(s2.data(), n);
        CAPTURE(isa->name);
        CHECK(max_rel1(g2.data(), gref.data(), n) <= 1e-6);
        CHECK(max_rel1(s2.data(), sref.data(), n) <= 1e-6);
    }
}

TEST_CASE("ops: conv1d channels-last matches torch nn.Conv1d (stride, padding)") {
    for (const char* name : {"conv_ev1", "conv_ev2", "conv_odd", "conv_s3"}) {
        const std::string n = name;
        auto x = load((n + "_x").c_str()), w = load((n + "_w").c_str()), b = load((n + "_b").c_str());
        auto ref = load((n + "_y").c_str());
        auto cfg = load_i((n + "_cfg").c_str());
        REQUIRE(cfg.size() == 6);
        const int64_t L = cfg[0], ci = cfg[1], co = cfg[2], K = cfg[3], s = cfg[4], p = cfg[5];
        const int64_t Lo = multiact::conv1d_out_len(L, K, s, p);
        REQUIRE(Lo * co == (int64_t)ref.size());
        std::vector<float> y(ref.size(), NAN);
        multiact::conv1d(nullptr, x.data(), L, ci, w.data(), b.data(), co, K, s, p, y.data());
        const double e = max_abs_diff(y.data(), ref.data(), ref.size());
        std::vector<float> ys(ref.size(), NAN);
        multiact::isa::conv1d_with(multiact::isa::be_scalar, nullptr, x.data(), L, ci, w.data(), b.data(), co, K, s, p, ys.data());
        const double es = max_abs_diff(ys.data(), ref.data(), ref.size());
        MESSAGE(n << " [" << L << "x" << ci << "] -> [" << Lo << "x" << co << "]: scalar " << es << ", "
                  << std::string(multiact::isa::active().name) << " " << e);
        CHECK(e <= 1e-5);
        CHECK(es <= 1e-5);
        for (const backend* isa : simd_isas()) {
            std::vector<float> yi(ref.size(), NAN);
            multiact::isa::conv1d_with(*isa, nullptr, x.data(), L, ci, w.data(), b.data(), co, K, s, p, yi.data());
            CAPTURE(isa->name);
            CHECK(max_abs_diff(yi.data(), ref.data(), ref.size()) <= 1e-5);
        }
    }
    CHECK(multiact::conv1d_out_len(196, 4, 2, 1) == 98);
    CHECK(multiact::conv1d_out_len(98, 4, 2, 1) == 49);
    CHECK(multiact::conv1d_out_len(2, 5, 1, 1) == 0);
    CHECK(multiact::conv1d_out_len(10, 3, 0, 0) == 0);
}

// Bidirectional nn.GRU: gi = W_ih x + b_ih, gh = W_hh h + b_hh by a naive
// matrix-vector product, then gru_combine; forward over t = 0..T-1 and the
// reverse direction over t = T-1..0 with its own weights.
TEST_CASE("ops: gru_combine runs a bidirectional nn.GRU sequence") {
    auto x = load("gru_x"), h0 = load("gru_h0"), yref = load("gru_y"), hnref = load("gru_hn");
    const int64_t H = (int64_t)h0.size() / 2;
    const int64_t I = (int64_t)load("gru_weight_ih_l0").size() / (3 * H);
    const int64_t T = (int64_t)x.size() / I;
    REQUIRE(T * I == (int64_t)x.size());
    std::vector<float> y(T * 2 * H), hn(2 * H);
    for (int dir = 0; dir < 2; dir++) {
        const std::string sfx = dir ? "_reverse" : "";
        auto wih = load(("gru_weight_ih_l0" + sfx).c_str()), whh = load(("gru_weight_hh_l0" + sfx).c_str());
        auto bih = load(("gru_bias_ih_l0" + sfx).c_str()), bhh = load(("gru_bias_hh_l0" + sfx).c_str());
        std::vector<float> h(h0.begin() + dir * H, h0.begin() + (dir + 1) * H), gi(3 * H), gh(3 * H), hnew(H);
        for (int64_t s = 0; s < T; s++) {
            const int64_t t = dir ? T - 1 - s : s;
            for (int64_t r = 0; r < 3 * H; r++) {
                double a = bih[r], c = bhh[r];
                for (int64_t k = 0; k < I; k++) a += (double)wih[r * I + k] * x[t * I + k];
                for (int64_t k = 0; k < H; k++) c += (double)whh[r * H + k] * h[k];
                gi[r] = (float)a;
                gh[r] = (float)c;
            }
            multiact::gru_combine(gi.data(), gh.data(), h.data(), H, hnew.data());
            h = hnew;
            for (int64_t j = 0; j < H; j++) y[t * 2 * H + dir * H + j] = h[j];
        }
        for (int64_t j = 0; j < H; j++) hn[dir * H + j] = h[j];
    }
    const double ey = max_abs_diff(y.data(), yref.data(), y.size());
    const double eh = max_abs_diff(hn.data(), hnref.data(), hn.size());
    MESSAGE("gru output " << ey << ", h_n " << eh);
    CHECK(ey <= 1e-5);
    CHECK(eh <= 1e-5);
    // In place (h_out == h) gives the same values.
    std::vector<float> gi(3 * H, 0.3f), gh(3 * H, -0.2f), h(H, 0.5f), h2(H);
    multiact::gru_combine(gi.data(), gh.data(), h.data(), H, h2.data());
    multiact::gru_combine(gi.data(), gh.data(), h.data(), H, h.data());
    CHECK(same_bits(h, h2));
}

TEST_CASE("ops: embedding_gather matches F.embedding and rejects bad ids") {
    auto table = load("emb_table"), ref = load("emb_y");
    auto ids64 = load_i("emb_ids");
    std::vector<int32_t> ids(ids64.begin(), ids64.end());
    const int64_t n = 16, vocab = (int64_t)table.size() / n;
    std::vector<float> out(ids.size() * n);
    REQUIRE(multiact::embedding_gather(table.data(), vocab, n, ids.data(), (int64_t)ids.size(), out.data()));
    CHECK(max_abs_diff(out.data(), ref.data(), ref.size()) == 0.0);
    const int32_t bad[] = {3, (int32_t)vocab};
    const int32_t neg[] = {-1};
    CHECK_FALSE(multiact::embedding_gather(table.data(), vocab, n, bad, 2, out.data()));
    CHECK_FALSE(multiact::embedding_gather(table.data(), vocab, n, neg, 1, out.data()));
}

TEST_CASE("ops: elementwise helpers (hand-derived)") {
    std::vector<float> y = {1, 2, 3, 4, 5, 6}, x = {0.5f, -1, 2, 0, 1, -2};
    multiact::add_inplace(y.data(), x.data(), 6);
    CHECK(y == std::vector<float>{1.5f, 1, 5, 4, 6, 4});
    multiact::mul_inplace(y.data(), x.data(), 6);
    CHECK(y == std::vector<float>{0.75f, -1, 10, 0, 6, -8});
    multiact::scale_inplace(y.data(), -2.0f, 6);
    CHECK(y == std::vector<float>{-1.5f, 2, -20, 0, -12, 16});
    const float row[3] = {1, 10, 100};
    multiact::add_row_broadcast(y.data(), 2, 3, row);
    CHECK(y == std::vector<float>{-0.5f, 12, 80, 1, -2, 116});
}

TEST_CASE("ops: every SIMD twin equals the scalar oracle bit for bit on odd sizes and tails") {
    std::mt19937 g(7);
    auto isas = simd_isas();
    MESSAGE("SIMD sets tested: " << isas.size() << " (active " << std::string(multiact::isa::active().name) << ")");
    const backend* sc = &multiact::isa::be_scalar;
    double worst_sm = 0, worst_ln = 0, worst_ge = 0, worst_si = 0;
    for (const backend* isa : isas) {
        CAPTURE(isa->name);
        for (int64_t n : kSizes) {
            CAPTURE(n);
            // softmax with and without a mask; a guard value after the row must survive.
            auto x = randv(g, n + 1, -8, 8);
            std::vector<uint8_t> mask(n);
            for (auto& m : mask) m = (g() % 4) == 0;
            for (int masked = 0; masked < 2; masked++) {
                std::vector<float> a = x, b = x;
                sc->softmax_row(a.data(), n, 0.37f, masked ? mask.data() : nullptr);
                isa->softmax_row(b.data(), n, 0.37f, masked ? mask.data() : nullptr);
                CHECK(b[n] == x[n]);
                worst_sm = std::fmax(worst_sm, max_abs_diff(a.data(), b.data(), n));
                CHECK(same_bits(a.data(), b.data(), (size_t)n));
                for (int64_t k = 0; k < n; k++)
                    if (masked && mask[k]) CHECK(b[k] == 0.0f);
            }
            // layer norm with and without affine parameters
            auto gam = randv(g, n, 0.5f, 1.5f), bet = randv(g, n, -0.2f, 0.2f);
            auto xs = randv(g, n, -3, 5);
            std::vector<float> a(n + 1, 42.0f), b(n + 1, 42.0f);
            sc->layer_norm_row(xs.data(), n, gam.data(), bet.data(), 1e-5f, a.data());
            isa->layer_norm_row(xs.data(), n, gam.data(), bet.data(), 1e-5f, b.data());
            CHECK(b[n] == 42.0f);
            worst_ln = std::fmax(worst_ln, max_abs_diff(a.data(), b.data(), n));
            CHECK(same_bits(a.data(), b.data(), (size_t)n));
            sc->layer_norm_row(xs.data(), n, nullptr, nullptr, 1e-12f, a.data());
            isa->layer_norm_row(xs.data(), n, nullptr, nullptr, 1e-12f, b.data());
            CHECK(same_bits(a.data(), b.data(), (size_t)n));
            sc->layer_norm_row(xs.data(), n, gam.data(), nullptr, 1e-5f, a.data());
            isa->layer_norm_row(xs.data(), n, gam.data(), nullptr, 1e-5f, b.data());
            CHECK(same_bits(a.data(), b.data(), (size_t)n));
            // gelu / silu over a wide range
            auto v = randv(g, n + 1, -12, 12);
            std::vector<float> ga = v, gb = v, sa = v, sb = v;
            sc->gelu(ga.data(), n);
            isa->gelu(gb.data(), n);
            sc->silu(sa.data(), n);
            isa->silu(sb.data(), n);
            CHECK(gb[n] == v[n]);
            CHECK(sb[n] == v[n]);
            worst_ge = std::fmax(worst_ge, max_rel1(gb.data(), ga.data(), n));
            worst_si = std::fmax(worst_si, max_rel1(sb.data(), sa.data(), n));
            CHECK(same_bits(ga.data(), gb.data(), (size_t)n));
            CHECK(same_bits(sa.data(), sb.data(), (size_t)n));
            // gelu backward dx += dy gelu'(x): the element past n stays untouched
            {
                auto dy = randv(g, n + 1, -2, 2), d0 = randv(g, n + 1, -1, 1);
                std::vector<float> da = d0, db = d0;
                sc->gelu_backward(v.data(), dy.data(), da.data(), n);
                isa->gelu_backward(v.data(), dy.data(), db.data(), n);
                CHECK(db[n] == d0[n]);
                CHECK(same_bits(da.data(), db.data(), (size_t)n));
                // against the derivative in double: Phi(x) + x phi(x)
                double worst = 0;
                for (int64_t k = 0; k < n; k++) {
                    const double xv = v[k];
                    const double gd = 0.5 * std::erfc(-xv / std::sqrt(2.0)) + xv * std::exp(-0.5 * xv * xv) / std::sqrt(2.0 * M_PI);
                    const double ref = (double)d0[k] + (double)dy[k] * gd;
                    worst = std::fmax(worst, std::fabs((double)db[k] - ref) / (1.0 + std::fabs(ref)));
                }
                CHECK(worst <= 1e-6);
            }
            // layer norm backward dx += dL/dx: bit for bit across backends, and against the
            // derivative in double, dx = r (g - mean(g) - h mean(g h)), g = dy gamma, h = (x - mean) r
            for (int affine = 0; affine < 2; affine++) {
                auto dy = randv(g, n + 1, -2, 2), d0 = randv(g, n + 1, -1, 1);
                const float* gm = affine ? gam.data() : nullptr;
                std::vector<float> da = d0, db = d0;
                sc->layer_norm_backward_row(xs.data(), dy.data(), n, gm, 1e-5f, da.data());
                isa->layer_norm_backward_row(xs.data(), dy.data(), n, gm, 1e-5f, db.data());
                CHECK(db[n] == d0[n]);
                CHECK(same_bits(da.data(), db.data(), (size_t)n));
                double mean = 0, var = 0, m1 = 0, m2 = 0;
                for (int64_t k = 0; k < n; k++) mean += xs[k];
                mean /= (double)n;
                for (int64_t k = 0; k < n; k++) var += (xs[k] - mean) * (xs[k] - mean);
                const double r = 1.0 / std::sqrt(var / (double)n + 1e-5);
                for (int64_t k = 0; k < n; k++) {
                    const double gk = (double)dy[k] * (gm ? (double)gm[k] : 1.0);
                    m1 += gk;
                    m2 += gk * (xs[k] - mean) * r;
                }
                m1 /= (double)n;
                m2 /= (double)n;
                double worst = 0;
                for (int64_t k = 0; k < n; k++) {
                    const double gk = (double)dy[k] * (gm ? (double)gm[k] : 1.0);
                    const double ref = (double)d0[k] + r * (gk - m1 - (xs[k] - mean) * r * m2);
                    worst = std::fmax(worst, std::fabs((double)db[k] - ref) / (1.0 + std::fabs(ref)));
                }
                CHECK(worst <= 2e-5);
                // y += x leaves the element past n alone
                std::vector<float> ya = d0, yb = d0;
                sc->add_row(ya.data(), dy.data(), n);
                isa->add_row(yb.data(), dy.data(), n);
                CHECK(yb[n] == d0[n]);
                CHECK(same_bits(ya.data(), yb.data(), (size_t)n));
                for (int64_t k = 0; k < n; k++) CHECK(yb[k] == d0[k] + dy[k]);
            }
            // dot_f32 (16 lanes) on the same lengths
            const float da = sc->dot_f32(n, v.data(), xs.data()), db = isa->dot_f32(n, v.data(), xs.data());
            CHECK(std::memcmp(&da, &db, 4) == 0);
        }
        // special values: -inf scores, huge and tiny inputs, signed zeros
        {
            const float inf = std::numeric_limits<float>::infinity();
            std::vector<float> sp = {-inf, 0.0f, -0.0f, 88.5f, -88.5f, 1e-30f, -1e-30f, 30.0f, -30.0f, 1e20f, -1e20f,
                                     3.4e38f, -3.4e38f, 0.875f * 1.41421356f, -0.875f * 1.41421356f, 1e-40f, 7.0f};
            for (int64_t n : {(int64_t)sp.size(), (int64_t)5}) {
                std::vector<float> a = sp, b = sp;
                sc->softmax_row(a.data(), n, 1.0f, nullptr);
                isa->softmax_row(b.data(), n, 1.0f, nullptr);
                CHECK(same_bits(a.data(), b.data(), (size_t)n));
            }
            std::vector<float> ga = sp, gb = sp, sa = sp, sb = sp;
            ga.erase(ga.begin()), gb.erase(gb.begin()), sa.erase(sa.begin()), sb.erase(sb.begin());  // finite only
            sc->gelu(ga.data(), (int64_t)ga.size());
            isa->gelu(gb.data(), (int64_t)gb.size());
            sc->silu(sa.data(), (int64_t)sa.size());
            isa->silu(sb.data(), (int64_t)sb.size());
            CHECK(same_bits(ga.data(), gb.data(), ga.size()));
            CHECK(same_bits(sa.data(), sb.data(), sa.size()));
        }
        // conv tiles on odd channel counts (tails of the 16-channel block)
        for (int64_t ci : {1, 3, 17, 33}) {
            const int64_t co = 1 + g() % 40, K = 1 + g() % 5, L = 5 + g() % 30, s = 1 + g() % 3, p = g() % 3;
            if (multiact::conv1d_out_len(L, K, s, p) <= 0) continue;
            const int64_t Lo = multiact::conv1d_out_len(L, K, s, p);
            auto x = randv(g, L * ci, -1, 1), w = randv(g, co * ci * K, -1, 1), bias = randv(g, co, -1, 1);
            std::vector<float> a(Lo * co), b(Lo * co);
            multiact::isa::conv1d_with(*sc, nullptr, x.data(), L, ci, w.data(), bias.data(), co, K, s, p, a.data());
            multiact::isa::conv1d_with(*isa, nullptr, x.data(), L, ci, w.data(), bias.data(), co, K, s, p, b.data());
            CHECK(same_bits(a.data(), b.data(), a.size()));
        }
    }
    MESSAGE("worst SIMD-vs-scalar (0 = bit-identical): softmax abs " << worst_sm << ", layer_norm abs " << worst_ln << ", gelu rel1 "
                                                 << worst_ge << ", silu rel1 " << worst_si);
}

TEST_CASE("ops: row-parallel ops give identical bits for 1, 2 and 3 threads") {
    std::mt19937 g(11);
    const int64_t rows = 37, n = 263;
    auto x = randv(g, rows * n, -4, 4), gam = randv(g, n, 0.5f, 1.5f), bet = randv(g, n, -1, 1);
    std::vector<uint8_t> mask(n);
    for (auto& m : mask) m = (g() % 5) == 0;
    const int64_t L = 50, ci = 37, co = 45, K = 4;
    auto cx = randv(g, L * ci, -1, 1), cw = randv(g, co * ci * K, -1, 1), cb = randv(g, co, -1, 1);
    const int64_t Lo = multiact::conv1d_out_len(L, K, 2, 1);
    std::vector<float> ln_ref, sm_ref, cv_ref;
    for (int nt : {1, 2, 3}) {
        multiact_error err{};
        multiact::pool* p = multiact::pool_create(nt, &err);
        REQUIRE(p != nullptr);
        std::vector<float> ln(rows * n), sm = x, cv(Lo * co);
        multiact::layer_norm(p, x.data(), rows, n, gam.data(), bet.data(), 1e-5f, ln.data());
        multiact::softmax_rows(p, sm.data(), rows, n, 0.125f, mask.data());
        multiact::conv1d(p, cx.data(), L, ci, cw.data(), cb.data(), co, K, 2, 1, cv.data());
        multiact::pool_free(p);
        if (nt == 1) {
            ln_ref = ln, sm_ref = sm, cv_ref = cv;
            continue;
        }
        CAPTURE(nt);
        CHECK(same_bits(ln, ln_ref));
        CHECK(same_bits(sm, sm_ref));
        CHECK(same_bits(cv, cv_ref));
    }
    // layer_norm in place equals out of place
    std::vector<float> inplace = x;
    multiact::layer_norm(nullptr, inplace.data(), rows, n, gam.data(), bet.data(), 1e-5f, inplace.data());
    CHECK(same_bits(inplace, ln_ref));
}
