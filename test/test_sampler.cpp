// test_sampler.cpp — the cosine schedule against the float64 table of
// docs/backbone.md §7.7, the Philox RNG against Random123's known-answer vectors,
// the DDPM loop's mechanics on a toy model, and the 50-step CFG sample of the
// real denoiser against the PyTorch reference (gen_mdm.py, injected noise).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "core/arena.h"
#include "io/mact.h"
#include "model/mdm.h"
#include "core/pool.h"
#include "core/rng.h"
#include "model/sampler.h"
#include "model/schedule.h"
#include "test_util.h"

using multiact_test::fixture;
using multiact_test::must_load_npy;

TEST_CASE("schedule: cosine 50-step tables equal docs/backbone.md §7.7") {
    multiact::schedule s;
    multiact_error err{};
    REQUIRE(multiact::schedule_cosine(50, &s, &err) == MULTIACT_OK);
    // t, beta, abar, posterior variance, log variance (clipped), coef1, coef2, sigma (rows of docs/backbone.md §7.7).
    struct row { int t; double beta, abar, var, logvar, c1, c2, sigma; };
    const row rows[] = {
        {0, 0.0017475135338653747, 0.99825248646613463, 0, -6.7361613348922935, 1, 0, 0.0344557059},
        {1, 0.0036889547265388511, 0.99456997823790627, 0.0011871956675101093, -6.7361613348922935,
         0.6787689312248445, 0.32123026076730782, 0.0344557059},
        {2, 0.0056337910485281251, 0.98896677879737471, 0.0027726814712386513, -5.8879403868732414,
         0.50923246444917547, 0.4907636903505801, 0.0526562577},
        {10, 0.021790704870162436, 0.8791224851186572, 0.018260380282285184, -4.003021578058175,
         0.17089704657319507, 0.82880894886209355, 0.135130975},
        {25, 0.063049777350633329, 0.46270686201731814, 0.059395973391981778, -2.8235288429250236,
         0.082464489343691896, 0.91186743466737263, 0.243712891},
        {48, 0.74975700351574837, 0.00097119302987125615, 0.74757323461818215, -0.29092300578295632,
         0.046753522011354506, 0.4987859121055, 0.864623175},
        {49, 0.999, 9.7119302987125696e-07, 0.99803074744366416, -0.0019711940834747413, 0.031132836325463691,
         0.031592095463485986, 0.999014888},
    };
    auto close = [](double a, double b) { return std::fabs(a - b) <= 1e-13 * std::fmax(1.0, std::fabs(b)); };
    for (const row& r : rows) {
        CAPTURE(r.t);
        CHECK(close(s.betas[r.t], r.beta));
        CHECK(close(s.alphas_cumprod[r.t], r.abar));
        CHECK(close(s.posterior_variance[r.t], r.var));
        CHECK(close(s.posterior_log_variance_clipped[r.t], r.logvar));
        CHECK(close(s.coef1[r.t], r.c1));
        CHECK(close(s.coef2[r.t], r.c2));
        const multiact::step_coefs c = multiact::schedule_step(s, r.t);
        CHECK(c.sigma == doctest::Approx(r.sigma).epsilon(1e-7));
        CHECK(c.coef1 == (float)r.c1);
        CHECK(c.coef2 == (float)r.c2);
    }
    CHECK(multiact::schedule_cosine(0, &s, &err) == MULTIACT_ERR_MODEL);
}

TEST_CASE("schedule: every entry equals the NumPy float64 tables of the reference script") {
    multiact::schedule s;
    multiact_error err{};
    REQUIRE(multiact::schedule_cosine(50, &s, &err) == MULTIACT_OK);
    multiact_test::npy t = must_load_npy(fixture("mdm/schedule.npy"));
    REQUIRE(t.descr == "<f8");
    REQUIRE(t.shape.size() == 2);
    REQUIRE(t.shape[1] == 50);
    const double* v = reinterpret_cast<const double*>(t.bytes.data());
    const std::vector<double>* cols[] = {&s.betas, &s.alphas_cumprod, &s.posterior_variance,
                                         &s.posterior_log_variance_clipped, &s.coef1, &s.coef2};
    for (int k = 0; k < 6; k++)
        for (int i = 0; i < 50; i++) {
            CAPTURE(k);
            CAPTURE(i);
            CHECK(std::fabs((*cols[k])[i] - v[k * 50 + i]) <= 1e-15 * std::fmax(1.0, std::fabs(v[k * 50 + i])));
        }
}

TEST_CASE("rng: Philox4x32-10 reproduces Random123's known-answer vectors") {
    struct kat { uint32_t ctr[4], key[2], out[4]; };
    const kat kats[] = {
        {{0, 0, 0, 0}, {0, 0}, {0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}},
        {{0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}, {0xffffffff, 0xffffffff},
         {0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}},
        {{0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0},
         {0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}},
    };
    for (const kat& k : kats) {
        uint32_t out[4];
        multiact::philox4x32_10(k.ctr, k.key, out);
        for (int i = 0; i < 4; i++) CHECK(out[i] == k.out[i]);
    }
}

TEST_CASE("rng: Box-Muller normals have the standard moments and are random-access") {
    const int64_t n = 1 << 20;
    std::vector<float> z(n);
    multiact::rng_normal(10, 3, 0, n, z.data());
    double s1 = 0, s2 = 0, s4 = 0;
    int64_t within1 = 0;
    for (float v : z) {
        s1 += v;
        s2 += (double)v * v;
        s4 += (double)v * v * v * v;
        within1 += std::fabs(v) < 1.0f;
    }
    const double mean = s1 / n, var = s2 / n - mean * mean;
    CHECK(std::fabs(mean) < 0.005);
    CHECK(std::fabs(var - 1.0) < 0.006);
    CHECK(std::fabs(s4 / n - 3.0) < 0.05);                    // kurtosis of N(0, 1)
    CHECK(std::fabs((double)within1 / n - 0.6826894921) < 0.002);
    // A window starting mid-block equals the same slice of the full stream.
    std::vector<float> w(37);
    multiact::rng_normal(10, 3, 1001, 37, w.data());
    CHECK(std::memcmp(w.data(), z.data() + 1001, 37 * sizeof(float)) == 0);
    // Threads give the same values.
    multiact_error err{};
    multiact::pool* p = multiact::pool_create(2, &err);
    REQUIRE(p);
    std::vector<float> zp(n);
    multiact::rng_normal_par(p, 10, 3, n, zp.data());
    multiact::pool_free(p);
    CHECK(std::memcmp(zp.data(), z.data(), (size_t)n * sizeof(float)) == 0);
    // Other seeds and draws are other streams.
    std::vector<float> a(64), b(64), c(64);
    multiact::rng_normal(10, 4, 0, 64, a.data());
    multiact::rng_normal(11, 3, 0, 64, b.data());
    multiact::rng_normal(10ull | (1ull << 32), 3, 0, 64, c.data());
    CHECK(std::memcmp(a.data(), z.data(), sizeof(float) * 64) != 0);
    CHECK(std::memcmp(b.data(), z.data(), sizeof(float) * 64) != 0);
    CHECK(std::memcmp(c.data(), z.data(), sizeof(float) * 64) != 0);
}

namespace {

// Toy model: x0 = 0.5 * x_t + t; the loop's calls are recorded.
struct toy {
    std::vector<int> denoise_t, pre_t, draws, progress;
    int cancel_at = -1;
    int64_t n = 5;
};

multiact_status toy_denoise(void* u, int32_t t, const float* x_t, float* x0, multiact_error*) {
    toy& c = *static_cast<toy*>(u);
    c.denoise_t.push_back(t);
    for (int64_t i = 0; i < c.n; i++) x0[i] = 0.5f * x_t[i] + (float)t;
    return MULTIACT_OK;
}
multiact_status toy_noise(void* u, int32_t draw, float* out, multiact_error*) {
    toy& c = *static_cast<toy*>(u);
    c.draws.push_back(draw);
    for (int64_t i = 0; i < c.n; i++) out[i] = (float)(draw + i) * 0.01f;
    return MULTIACT_OK;
}
multiact_status toy_pre(void* u, int32_t t, float* x_t, multiact_error*) {
    toy& c = *static_cast<toy*>(u);
    c.pre_t.push_back(t);
    x_t[0] += 1.0f;  // an edit the model must see
    return MULTIACT_OK;
}
int toy_progress(int32_t step, int32_t n_steps, void* u) {
    toy& c = *static_cast<toy*>(u);
    CHECK(n_steps == 50);
    c.progress.push_back(step);
    return step == c.cancel_at ? 1 : 0;
}

}  // namespace

TEST_CASE("sampler: loop order, hook before the model, posterior step by hand, no noise at t = 0, cancel") {
    multiact::schedule s;
    multiact_error err{};
    REQUIRE(multiact::schedule_cosine(50, &s, &err) == MULTIACT_OK);
    toy c;
    multiact::sampler_fns fns;
    fns.denoise = toy_denoise;
    fns.noise = toy_noise;
    fns.pre_step = toy_pre;
    fns.user = &c;
    fns.progress = toy_progress;
    fns.progress_user = &c;
    std::vector<float> x(5), x0(5), nz(5);
    REQUIRE(multiact::sample_ddpm(s, fns, 5, x.data(), x0.data(), nz.data(), &err) == MULTIACT_OK);
    REQUIRE(c.denoise_t.size() == 50);
    for (int k = 0; k < 50; k++) {
        CHECK(c.denoise_t[k] == 49 - k);
        CHECK(c.pre_t[k] == 49 - k);
        CHECK(c.progress[k] == k + 1);
    }
    REQUIRE(c.draws.size() == 51);
    for (int d = 0; d < 51; d++) CHECK(c.draws[d] == d);

    // Replay by hand in double from the formulas of docs/backbone.md §7.3–7.5, rounding where float32 does.
    std::vector<float> y(5);
    for (int i = 0; i < 5; i++) y[i] = i * 0.01f;  // draw 0
    for (int k = 0; k < 50; k++) {
        const int t = 49 - k;
        y[0] += 1.0f;
        for (int i = 0; i < 5; i++) {
            const float xo = 0.5f * y[i] + (float)t;
            const float mean = (float)s.coef1[t] * xo + (float)s.coef2[t] * y[i];
            const float sigma = std::exp(0.5f * (float)s.posterior_log_variance_clipped[t]);
            y[i] = t > 0 ? mean + sigma * ((float)(1 + k + i) * 0.01f) : mean;
        }
    }
    for (int i = 0; i < 5; i++) CHECK(x[i] == y[i]);
    // At t = 0: x = coef1[0] x0 + coef2[0] x_t = x0 exactly (coef1 = 1, coef2 = 0), no noise.
    CHECK((float)s.coef1[0] == 1.0f);
    CHECK((float)s.coef2[0] == 0.0f);

    toy d;
    d.cancel_at = 10;
    fns.user = &d;
    fns.progress_user = &d;
    CHECK(multiact::sample_ddpm(s, fns, 5, x.data(), x0.data(), nz.data(), &err) == MULTIACT_ERR_CANCELLED);
    CHECK(d.denoise_t.size() == 10);
    CHECK(std::string(err.message).find("step 10") != std::string::npos);
}

namespace {

// Records x_t at step `at` (full run) or writes it there (resumed run).
struct resume_toy {
    toy base;
    int32_t at = 46;
    bool write = false;
    std::vector<float> saved;
};
multiact_status resume_toy_pre(void* u, int32_t t, float* x_t, multiact_error* e) {
    resume_toy& c = *static_cast<resume_toy*>(u);
    if (t == c.at) {
        if (c.write) std::memcpy(x_t, c.saved.data(), sizeof(float) * c.saved.size());
        else c.saved.assign(x_t, x_t + c.base.n);
    }
    return toy_pre(&c.base, t, x_t, e);
}
multiact_status resume_toy_denoise(void* u, int32_t t, const float* x_t, float* x0, multiact_error* e) {
    return toy_denoise(&static_cast<resume_toy*>(u)->base, t, x_t, x0, e);
}
multiact_status resume_toy_noise(void* u, int32_t draw, float* out, multiact_error* e) {
    return toy_noise(&static_cast<resume_toy*>(u)->base, draw, out, e);
}
int resume_toy_progress(int32_t step, int32_t n_steps, void* u) {
    return toy_progress(step, n_steps, &static_cast<resume_toy*>(u)->base);
}

}  // namespace

TEST_CASE("sampler: a loop resumed at t_start continues the trajectory bit for bit, skipping the steps before") {
    multiact::schedule s;
    multiact_error err{};
    REQUIRE(multiact::schedule_cosine(50, &s, &err) == MULTIACT_OK);
    multiact::sampler_fns fns;
    fns.denoise = resume_toy_denoise;
    fns.noise = resume_toy_noise;
    fns.pre_step = resume_toy_pre;
    fns.progress = resume_toy_progress;
    std::vector<float> full(5), resumed(5), x0(5), nz(5);
    resume_toy a;
    fns.user = fns.progress_user = &a;
    REQUIRE(multiact::sample_ddpm(s, fns, 5, full.data(), x0.data(), nz.data(), &err) == MULTIACT_OK);
    REQUIRE(a.saved.size() == 5);

    resume_toy b;
    b.write = true;
    b.saved = a.saved;
    fns.user = fns.progress_user = &b;
    fns.t_start = 46;
    std::fill(resumed.begin(), resumed.end(), std::nanf(""));  // nothing of x may be read before t_start
    REQUIRE(multiact::sample_ddpm(s, fns, 5, resumed.data(), x0.data(), nz.data(), &err) == MULTIACT_OK);
    CHECK(std::memcmp(full.data(), resumed.data(), sizeof(float) * 5) == 0);
    REQUIRE(b.base.denoise_t.size() == 47);  // t = 46 … 0
    CHECK(b.base.denoise_t.front() == 46);
    CHECK(b.base.pre_t.front() == 46);
    REQUIRE(b.base.draws.size() == 47);  // no x_T draw; the draws of steps k = 3 … 49
    CHECK(b.base.draws.front() == 4);
    REQUIRE(b.base.progress.size() == 50);  // every step is reported, skipped ones too
    CHECK(b.base.progress.back() == 50);

    fns.t_start = 50;
    CHECK(multiact::sample_ddpm(s, fns, 5, resumed.data(), x0.data(), nz.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("start step 50") != std::string::npos);
    fns.t_start = 10;
    fns.pre_step = nullptr;
    CHECK(multiact::sample_ddpm(s, fns, 5, resumed.data(), x0.data(), nz.data(), &err) == MULTIACT_ERR_INVALID_ARG);
}

namespace {

struct samp_ctx {
    const multiact::mdm_model* m = nullptr;
    multiact::pool* p = nullptr;
    multiact::arena* scratch = nullptr;
    const multiact::mdm_text* text = nullptr;
    const float* noise = nullptr;  // [B][51][T][F]
    int B = 0, T = 0;
};

multiact_status samp_denoise(void* u, int32_t t, const float* x_t, float* x0, multiact_error* err) {
    samp_ctx& c = *static_cast<samp_ctx*>(u);
    c.scratch->reset();
    multiact::mdm_step s;
    s.B = c.B;
    s.T = c.T;
    s.t = t;
    s.guidance = 2.5f;
    s.x_t = x_t;
    s.x0 = x0;
    s.text = c.text;
    return multiact::mdm_denoise(*c.m, c.p, c.scratch, s, err);
}
multiact_status samp_noise(void* u, int32_t draw, float* out, multiact_error*) {
    samp_ctx& c = *static_cast<samp_ctx*>(u);
    const size_t per = (size_t)c.T * MULTIACT_N_FEATURES;
    for (int b = 0; b < c.B; b++) std::memcpy(out + b * per, c.noise + ((size_t)b * 51 + draw) * per, per * sizeof(float));
    return MULTIACT_OK;
}

std::vector<float> sample_model(const std::string& model, int n_threads) {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE_MESSAGE(f.open(fixture("mdm/" + model + ".mact").c_str(), true, true, &err) == MULTIACT_OK, err.message);
    multiact::mdm_model m;
    REQUIRE_MESSAGE(multiact::mdm_load(f, "mdm.", &m, &err) == MULTIACT_OK, err.message);
    multiact_test::npy noise = must_load_npy(fixture("mdm/samp_noise.npy"));
    multiact_test::npy H = must_load_npy(fixture("mdm/samp_H_" + std::to_string(m.hp.text_dim) + ".npy"));
    multiact_test::npy pad = must_load_npy(fixture("mdm/samp_pad.npy"));
    const int B = (int)noise.shape[0], T = (int)noise.shape[2], N = (int)H.shape[1];
    REQUIRE(noise.shape[1] == 51);
    std::vector<float> nv = noise.f32(), Hv = H.f32();
    std::vector<uint8_t> padv(pad.bytes.begin(), pad.bytes.end());
    multiact::pool* p = n_threads > 1 ? multiact::pool_create(n_threads, &err) : nullptr;
    multiact::arena keep, scratch;
    REQUIRE(multiact::arena_init(&keep, multiact::mdm_text_bytes(m.hp, B, N) + 64, &err) == MULTIACT_OK);
    REQUIRE(multiact::arena_init(&scratch, multiact::mdm_scratch_bytes(m.hp, B, T, N, n_threads) + multiact::mdm_text_scratch_bytes(m.hp, B, N), &err) == MULTIACT_OK);
    multiact::mdm_text text;
    REQUIRE(multiact::mdm_encode_text(m, p, &keep, &scratch, Hv.data(), padv.data(), B, N, &text, &err) == MULTIACT_OK);
    multiact::schedule s;
    REQUIRE(multiact::schedule_cosine(m.hp.diffusion_steps, &s, &err) == MULTIACT_OK);
    samp_ctx c;
    c.m = &m;
    c.p = p;
    c.scratch = &scratch;
    c.text = &text;
    c.noise = nv.data();
    c.B = B;
    c.T = T;
    multiact::sampler_fns fns;
    fns.denoise = samp_denoise;
    fns.noise = samp_noise;
    fns.user = &c;
    const size_t n = (size_t)B * T * MULTIACT_N_FEATURES;
    std::vector<float> x(n), x0(n), nz(n);
    CHECK_MESSAGE(multiact::sample_ddpm(s, fns, (int64_t)n, x.data(), x0.data(), nz.data(), &err) == MULTIACT_OK, err.message);
    multiact::pool_free(p);
    multiact::arena_free(&keep);
    multiact::arena_free(&scratch);
    return x;
}

double compare_x0(const std::string& model, const std::string& ref, const std::vector<float>& x) {
    multiact_test::npy r = must_load_npy(fixture("mdm/" + ref + "_x0.npy"));
    std::vector<float> rv = r.f32();
    REQUIRE(rv.size() == x.size());
    const double e = multiact_test::max_abs_diff(x.data(), rv.data(), rv.size());
    std::printf("[sampler] 50-step CFG x0 %-10s vs torch(%-9s): max abs %.3g (|x0| max %.3g)\n", model.c_str(),
                ref.c_str(), e, multiact_test::max_abs(rv.data(), rv.size()));
    return e;
}

}  // namespace

TEST_CASE("sampler: 50-step CFG sample equals PyTorch with injected noise (full-size twin f32, 2 prompts padded)") {
    std::vector<float> x = sample_model("full_f32", 2);
    CHECK(compare_x0("full_f32", "full_f32", x) <= 1e-3);
}

TEST_CASE("sampler: 50-step CFG sample, small twins f32 (own and converter-written)") {
    std::vector<float> x = sample_model("small_f32", 1);
    CHECK(compare_x0("small_f32", "small_f32", x) <= 1e-3);
    std::vector<float> y = sample_model("conv_small", 2);
    CHECK(compare_x0("conv_small", "conv_small", y) <= 1e-3);
}

TEST_CASE("sampler: 50-step CFG sample with f16 / bf16 / q8_0 storage (vs their own weights and vs f32)") {
    // Half-precision weights match PyTorch on the same weights as closely as f32 does;
    // q8_0 also rounds activations to 8 bits. Bounds vs the f32 model are ~4x the observed.
    struct bound { const char* model; double own, f32; };
    const bound bounds[] = {{"full_f16", 1e-3, 6e-3}, {"full_bf16", 1e-3, 5e-2}, {"full_q8_0", 0.2, 0.25}};
    for (const bound& b : bounds) {
        std::vector<float> x = sample_model(b.model, 2);
        CHECK(compare_x0(b.model, b.model, x) <= b.own);
        CHECK(compare_x0(b.model, "full_f32", x) <= b.f32);
    }
}
