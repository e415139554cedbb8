// test_step_rule.cpp — the normalised guidance step x ← x − η‖x‖∇L/‖∇L‖
// (docs/method.md, "Normalised step"): one iteration by hand from
// guide_multiact_grad, r = 3 iterations against PyTorch autograd
// (test/ref/gen_steprule.py), no update on a zero gradient, the raw default
// unchanged, threads, per-sample norms, no heap, the rule through ParamGate,
// and the errors for bad values.
#include <doctest/doctest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <string>
#include <unistd.h>
#include <vector>

#include "guide/guidance.h"
#include "model/mdm.h"
#include "multiact.hpp"
#include "paramgate/paramgate.h"
#include "test_util.h"

using multiact_test::fixture;
using multiact_test::must_load_npy;

namespace multiact_test {
uint64_t heap_allocations();
}

namespace {

constexpr int32_t T = 64, F = 263, N = 9;

// The small twin with gen_steprule.py's text states, and a second one-token text.
struct twin {
    multiact::mact_file f;
    multiact::mdm_model m;
    multiact::arena keep, scratch, work;
    multiact::mdm_text text, one;  // one: a single real key ([CLS]) per sample
    std::vector<float> H, x;       // x [2][T][F] from the fixture
    std::vector<uint8_t> pad, pad_one;
    multiact::guide_step_consts c;

    twin() {
        multiact_error err{};
        REQUIRE_MESSAGE(f.open(fixture("mdm/small_f32.mact").c_str(), true, false, &err) == MULTIACT_OK, err.message);
        REQUIRE_MESSAGE(multiact::mdm_load(f, "mdm.", &m, &err) == MULTIACT_OK, err.message);
        REQUIRE(multiact::arena_init(&keep, 2 * multiact::mdm_text_bytes(m.hp, 2, N) + multiact::guide_consts_bytes(m.hp), &err) ==
                MULTIACT_OK);
        REQUIRE(multiact::arena_init(&scratch, multiact::mdm_scratch_bytes(m.hp, 2, T, N, 1) + multiact::mdm_text_scratch_bytes(m.hp, 2, N),
                                     &err) == MULTIACT_OK);
        REQUIRE(multiact::arena_init(&work, multiact::guide_arena_bytes(m.hp, T, N, m.hp.n_layers - 1), &err) == MULTIACT_OK);
        H = must_load_npy(fixture("steprule/s_H.npy")).f32();
        x = must_load_npy(fixture("steprule/s_x.npy")).f32();
        const auto p = must_load_npy(fixture("steprule/s_pad.npy"));
        pad.assign(p.bytes.begin(), p.bytes.end());
        REQUIRE(H.size() == (size_t)2 * N * m.hp.text_dim);
        REQUIRE(x.size() == (size_t)2 * T * F);
        REQUIRE_MESSAGE(multiact::mdm_encode_text(m, nullptr, &keep, &scratch, H.data(), pad.data(), 2, N, &text, &err) == MULTIACT_OK,
                        err.message);
        pad_one.assign((size_t)2 * N, 1);
        pad_one[0] = pad_one[N] = 0;
        REQUIRE(multiact::mdm_encode_text(m, nullptr, &keep, &scratch, H.data(), pad_one.data(), 2, N, &one, &err) == MULTIACT_OK);
        c.wv_te = keep.alloc_n<float>((size_t)m.hp.n_layers * m.hp.latent_dim);
        REQUIRE(c.wv_te != nullptr);
        REQUIRE(multiact::guide_prepare_step(m, nullptr, &scratch, 49, &c, &err) == MULTIACT_OK);
    }
    std::vector<float> sample(int b) const { return std::vector<float>(x.begin() + (size_t)b * T * F, x.begin() + (size_t)(b + 1) * T * F); }
    ~twin() {
        multiact::arena_free(&keep);
        multiact::arena_free(&scratch);
        multiact::arena_free(&work);
    }
};

double norm(const float* a, size_t n) {
    double s = 0;
    for (size_t i = 0; i < n; i++) s += (double)a[i] * (double)a[i];
    return std::sqrt(s);
}

multiact::guide_params normalized(int32_t token, float eta, int32_t iters) {
    multiact::guide_params gp;
    gp.layer = 5;
    gp.tokens[0] = token;
    gp.eta = eta;
    gp.iters = iters;
    gp.step_rule = multiact::GUIDE_STEP_NORMALIZED;
    return gp;
}

}  // namespace

TEST_CASE("step rule: one normalized iteration is x − η‖x‖g/‖g‖ with guide_multiact_grad's g, a step of η‖x‖") {
    twin W;
    multiact_error err{};
    for (float eta : {0.05f, 0.01f}) {
        CAPTURE(eta);
        std::vector<float> x = W.sample(1), g(x.size());
        float loss = 0;
        const multiact::guide_params gp = normalized(3, eta, 1);
        REQUIRE(multiact::guide_multiact_grad(W.m, nullptr, &W.work, W.text, 1, W.c, x.data(), T, gp, &loss, g.data(), &err) ==
                MULTIACT_OK);
        const double nx = norm(x.data(), x.size()), ng = norm(g.data(), g.size());
        REQUIRE(ng > 0);
        std::vector<float> want(x.size());
        for (size_t i = 0; i < x.size(); i++) want[i] = (float)((double)x[i] - (double)eta * nx * (double)g[i] / ng);
        std::vector<float> y = x;
        float l0 = 0;
        REQUIRE(multiact::guide_multiact(W.m, nullptr, &W.work, W.text, 1, W.c, y.data(), T, gp, &l0, &err) == MULTIACT_OK);
        CHECK(l0 == loss);  // the loss before the update is the one at x
        const double d = multiact_test::max_abs_diff(y.data(), want.data(), y.size());
        const double xmax = multiact_test::max_abs(x.data(), x.size());
        MESSAGE("η ", eta, ": max |y − (x − η‖x‖g/‖g‖)| ", d, " (max |x| ", xmax, "; ‖g‖ ", ng, ", ‖x‖ ", nx, ")");
        CHECK(d <= 2 * FLT_EPSILON * xmax);  // float rounding of the scale and of one multiply-subtract
        std::vector<float> dx(x.size());
        for (size_t i = 0; i < x.size(); i++) dx[i] = y[i] - x[i];
        const double frac = norm(dx.data(), dx.size()) / nx;
        MESSAGE("η ", eta, ": ‖Δx‖/‖x‖ = ", frac);
        CHECK(std::fabs(frac - eta) <= 1e-6 * eta);
    }
}

TEST_CASE("step rule: r = 3 normalized iterations match PyTorch autograd (small twin; each sample its token and norms)") {
    twin W;
    multiact_error err{};
    const auto ref = must_load_npy(fixture("steprule/small_f32_x3.npy")).f32();
    REQUIRE(ref.size() == W.x.size());
    const int32_t tokens[2] = {4, 3};  // gen_steprule.py's TOKENS
    std::vector<float> got(W.x.size());
    for (int32_t b = 0; b < 2; b++) {
        std::vector<float> xb = W.sample(b);
        std::vector<float> losses(3);
        REQUIRE_MESSAGE(multiact::guide_multiact(W.m, nullptr, &W.work, W.text, b, W.c, xb.data(), T, normalized(tokens[b], 0.02f, 3),
                                                 losses.data(), &err) == MULTIACT_OK,
                        err.message);
        CHECK(losses[2] < losses[0]);
        std::copy(xb.begin(), xb.end(), got.begin() + (size_t)b * T * F);
    }
    std::vector<float> moved(got.size()), moved_ref(got.size());
    for (size_t i = 0; i < got.size(); i++) {
        moved[i] = got[i] - W.x[i];
        moved_ref[i] = ref[i] - W.x[i];
    }
    const double ex = multiact_test::max_abs_diff(got.data(), ref.data(), ref.size()) / multiact_test::max_abs(ref.data(), ref.size());
    const double ed =
        multiact_test::max_abs_diff(moved.data(), moved_ref.data(), moved.size()) / multiact_test::max_abs(moved_ref.data(), moved.size());
    MESSAGE("normalized x3 vs PyTorch: relative error of x3 ", ex, ", of the displacement ", ed, " (max |Δx| ",
            multiact_test::max_abs(moved_ref.data(), moved_ref.size()), ")");
    CHECK(ex <= 1e-4);
    CHECK(ed <= 1e-4);
}

TEST_CASE("step rule: a zero gradient makes no update (one real key: the attention is 1, L = 0)") {
    twin W;
    multiact_error err{};
    std::vector<float> x = W.sample(0), g(x.size());
    multiact::guide_params gp = normalized(0, 0.05f, 3);
    float loss = -1;
    REQUIRE(multiact::guide_multiact_grad(W.m, nullptr, &W.work, W.one, 0, W.c, x.data(), T, gp, &loss, g.data(), &err) == MULTIACT_OK);
    CHECK(loss == 0.0f);
    REQUIRE(norm(g.data(), g.size()) == 0.0);  // 0/0 without the guard
    std::vector<float> y = x;
    REQUIRE(multiact::guide_multiact(W.m, nullptr, &W.work, W.one, 0, W.c, y.data(), T, gp, nullptr, &err) == MULTIACT_OK);
    CHECK(std::memcmp(y.data(), x.data(), x.size() * sizeof(float)) == 0);
}

TEST_CASE("step rule: the raw default is the paper's x − η∇L, bit for bit") {
    CHECK(multiact::guide_params{}.step_rule == multiact::GUIDE_STEP_RAW);
    CHECK(multiact_guidance_default_params().step_rule == MULTIACT_STEP_RAW);
    multiact_paramgate_rules zero{};
    CHECK(zero.step_rule == MULTIACT_STEP_RAW);  // a zero-initialized description is raw
    CHECK(multiact_multiact_default_params().step_rule == MULTIACT_STEP_GATE);
    twin W;
    multiact_error err{};
    multiact::guide_params gp;  // the default rule
    gp.layer = 5;
    gp.tokens[0] = 3;
    gp.eta = 50.0f;
    gp.iters = 3;
    std::vector<float> a = W.sample(1), b = a, g(a.size());
    REQUIRE(multiact::guide_multiact(W.m, nullptr, &W.work, W.text, 1, W.c, a.data(), T, gp, nullptr, &err) == MULTIACT_OK);
    for (int32_t it = 0; it < gp.iters; it++) {
        REQUIRE(multiact::guide_multiact_grad(W.m, nullptr, &W.work, W.text, 1, W.c, b.data(), T, gp, nullptr, g.data(), &err) ==
                MULTIACT_OK);
        for (size_t i = 0; i < b.size(); i++) b[i] -= gp.eta * g[i];
    }
    CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
    std::vector<float> c = W.sample(1);
    gp.step_rule = multiact::GUIDE_STEP_NORMALIZED;
    gp.eta = 0.02f;
    REQUIRE(multiact::guide_multiact(W.m, nullptr, &W.work, W.text, 1, W.c, c.data(), T, gp, nullptr, &err) == MULTIACT_OK);
    CHECK(multiact_test::max_abs_diff(c.data(), a.data(), a.size()) > 1e-3);
}

namespace {

const char* const PROMPTS[2] = {"a person walks backward while waving his right hand", "someone jumps and claps"};
const uint64_t SEEDS[2] = {10, 11};

struct api_env {
    multiact_model* m = nullptr;
    multiact_session* s = nullptr;
    api_env(int threads, int batch) {
        multiact_error err{};
        m = multiact_model_load(fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
        REQUIRE_MESSAGE(m != nullptr, err.message);
        multiact_session_params sp = multiact_session_default_params();
        sp.n_threads = threads;
        sp.max_batch = batch;
        sp.max_frames = 48;
        sp.max_guided_layer = 5;
        s = multiact_session_create(m, &sp, &err);
        REQUIRE_MESSAGE(s != nullptr, err.message);
    }
    ~api_env() {
        multiact_session_free(s);
        multiact_model_free(m);
    }
};

multiact_guidance_params fixed_normalized() {
    multiact_guidance_params g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_FIXED;
    g.layer = 4;
    g.tstop = 46;
    g.tokens[0] = 4;
    g.eta = 0.02f;
    g.step_rule = MULTIACT_STEP_NORMALIZED;
    return g;
}

std::vector<float> generate(api_env& e, const multiact_guidance_params& g, const char* const* prompts, const uint64_t* seeds, int n,
                            multiact_generate_params* gpp = nullptr) {
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    if (gpp) gp = *gpp;
    std::vector<float> out((size_t)n * gp.n_frames * MULTIACT_N_FEATURES);
    multiact_error err{};
    const multiact_status st = multiact_generate_guided(e.s, prompts, seeds, n, &gp, &g, out.data(), nullptr, &err);
    REQUIRE_MESSAGE(st == MULTIACT_OK, err.message);
    return out;
}

}  // namespace

TEST_CASE("step rule api: normalized is bit-identical at 1 and 2 threads, uses each sample's own norms, allocates nothing") {
    api_env e1(1, 2), e2(2, 2);
    const multiact_guidance_params g = fixed_normalized();
    const std::vector<float> a = generate(e1, g, PROMPTS, SEEDS, 2), b = generate(e2, g, PROMPTS, SEEDS, 2);
    CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
    const std::vector<float> bb = generate(e1, multiact_guidance_default_params(), PROMPTS, SEEDS, 2);
    multiact_guidance_params raw = g;
    raw.step_rule = MULTIACT_STEP_RAW;
    const std::vector<float> r = generate(e1, raw, PROMPTS, SEEDS, 2);
    const double moved = multiact_test::max_abs_diff(a.data(), bb.data(), a.size());
    const double moved_raw = multiact_test::max_abs_diff(r.data(), bb.data(), a.size());
    MESSAGE("normalized η 0.02 moved the motion by ", moved, "; raw η 0.02 by ", moved_raw);
    CHECK(moved > 1e-5);  // the twin's gradients are tiny: the raw η barely moves it (see gen_guidance.py)
    CHECK(moved > 10 * moved_raw);
    CHECK(std::memcmp(a.data(), r.data(), a.size() * sizeof(float)) != 0);
    // Each sample alone gives its bytes in the batch: no norm is shared across samples.
    const size_t per = a.size() / 2;
    for (int k = 0; k < 2; k++) {
        CAPTURE(k);
        const std::vector<float> one = generate(e1, g, PROMPTS + k, SEEDS + k, 1);
        CHECK(std::memcmp(one.data(), a.data() + (size_t)k * per, per * sizeof(float)) == 0);
    }
    // No heap allocation between the first and the last step (t = 49..47 are guided).
    std::vector<uint64_t> at;
    at.reserve(64);
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    gp.progress = [](int32_t, int32_t, void* u) {
        static_cast<std::vector<uint64_t>*>(u)->push_back(multiact_test::heap_allocations());
        return 0;
    };
    gp.progress_user = &at;
    generate(e2, g, PROMPTS, SEEDS, 2, &gp);
    REQUIRE(at.size() == 50);
    CHECK(at.front() == at.back());
}

namespace {

// Action-detail rules with θ at one layer and one step, φ = (0.02, 18), for this model.
multiact_paramgate_rules one_layer_rules(const multiact_model_info& info, const int32_t* layers, const int32_t* steps) {
    multiact_paramgate_rules r{};
    r.model_hash = info.file_hash;
    r.token_mode = MULTIACT_TOKEN_MODE_ACTION_DETAIL;
    r.eta = 0.02f;
    r.iters = 18;
    r.n_layers = 1;
    r.layers = layers;
    r.n_steps = 1;
    r.steps = steps;
    r.dim = info.text_dim;
    return r;
}

}  // namespace

TEST_CASE("step rule: bad values are errors that name step_rule") {
    twin W;
    multiact_error err{};
    std::vector<float> x = W.sample(0);
    multiact::guide_params gp = normalized(3, 0.02f, 1);
    gp.step_rule = 2;
    CHECK(multiact::guide_multiact(W.m, nullptr, &W.work, W.text, 0, W.c, x.data(), T, gp, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("step_rule 2") != std::string::npos);

    api_env e(1, 2);
    multiact_guidance_params g = fixed_normalized();
    const int32_t junk = 5;  // what a C caller could store
    std::memcpy(&g.step_rule, &junk, sizeof junk);
    std::vector<float> out((size_t)2 * 48 * MULTIACT_N_FEATURES);
    multiact_generate_params p = multiact_generate_default_params();
    p.n_frames = 48;
    CHECK(multiact_generate_guided(e.s, PROMPTS, SEEDS, 2, &p, &g, out.data(), nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("step_rule 5") != std::string::npos);

    multiact_model_info info{};
    REQUIRE(multiact_model_get_info(e.m, &info) == MULTIACT_OK);
    const int32_t layers[1] = {4}, steps[1] = {47};
    multiact_paramgate_rules r = one_layer_rules(info, layers, steps);
    const int32_t three = 3;
    std::memcpy(&r.step_rule, &three, sizeof three);
    CHECK(multiact_paramgate_create(&r, &err) == nullptr);
    CHECK(std::string(err.message).find("step_rule 3") != std::string::npos);
    CHECK(multiact_paramgate_write("/tmp/never_written.mact", &r, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("step_rule 3") != std::string::npos);
}

namespace {

// Scores every motion alike: the guided candidate wins (keep_backbone off).
multiact_status flat_scores(void*, const char* const*, const float*, int32_t n, int32_t, multiact_deviation* out, multiact_error*) {
    for (int32_t i = 0; i < n; i++) out[i] = multiact_deviation{};
    return MULTIACT_OK;
}

}  // namespace

TEST_CASE("step rule paramgate: a blob carries its rule to info, choice and generation; the caller may override it") {
    api_env e(1, 2);
    multiact_error err{};
    multiact_model_info info{};
    REQUIRE(multiact_model_get_info(e.m, &info) == MULTIACT_OK);
    const int32_t layers[1] = {4}, steps[1] = {47};
    multiact_paramgate_rules r = one_layer_rules(info, layers, steps);
    r.step_rule = MULTIACT_STEP_NORMALIZED;
    const std::string path = "/tmp/test_step_rule_" + std::to_string((long long)getpid()) + ".mact";
    REQUIRE_MESSAGE(multiact_paramgate_write(path.c_str(), &r, &err) == MULTIACT_OK, err.message);
    multiact_paramgate* gate = multiact_paramgate_load(path.c_str(), e.m, &err);
    std::remove(path.c_str());
    REQUIRE_MESSAGE(gate, err.message);
    multiact_paramgate_info pi{};
    REQUIRE(multiact_paramgate_get_info(gate, &pi) == MULTIACT_OK);
    CHECK(pi.step_rule == MULTIACT_STEP_NORMALIZED);
    multiact_paramgate_choice ch{};
    REQUIRE(multiact_paramgate_choose(e.s, gate, PROMPTS[0], 1.0f, 10, 4, &ch, &err) == MULTIACT_OK);
    CHECK(ch.step_rule == MULTIACT_STEP_NORMALIZED);
    REQUIRE(ch.token >= 0);

    multiact::deviation_scorer sc;
    sc.fn = flat_scores;
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    multiact_multiact_params mp = multiact_multiact_default_params();
    const size_t n = (size_t)48 * MULTIACT_N_FEATURES;
    // The guided motion of the chosen θ under each rule, as multiact_generate_guided makes it.
    multiact_guidance_params gd = multiact_guidance_default_params();
    gd.mode = MULTIACT_MODE_FIXED;
    gd.layer = ch.layer;
    gd.tstop = ch.tstop;
    gd.tokens[0] = ch.token;
    gd.eta = ch.eta;
    gd.iters = ch.iters;
    for (multiact_step_rule rule : {MULTIACT_STEP_GATE, MULTIACT_STEP_RAW, MULTIACT_STEP_NORMALIZED}) {
        CAPTURE((int)rule);
        mp.step_rule = rule;
        std::vector<float> out(n);
        multiact_multiact_report rep{};
        REQUIRE_MESSAGE(multiact::generate_multiact(e.s, sc, gate, PROMPTS[0], 10, &gp, &mp, out.data(), nullptr, &rep, &err) ==
                            MULTIACT_OK,
                        err.message);
        const multiact_step_rule used = rule == MULTIACT_STEP_GATE ? MULTIACT_STEP_NORMALIZED : rule;
        CHECK(rep.choice.step_rule == used);
        REQUIRE(rep.winner == 0);
        gd.step_rule = used;
        const std::vector<float> want = generate(e, gd, PROMPTS, SEEDS, 1);
        CHECK(std::memcmp(out.data(), want.data(), n * sizeof(float)) == 0);
    }
    const int32_t nine = 9;
    std::memcpy(&mp.step_rule, &nine, sizeof nine);
    std::vector<float> out(n);
    CHECK(multiact::generate_multiact(e.s, sc, gate, PROMPTS[0], 10, &gp, &mp, out.data(), nullptr, nullptr, &err) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("step_rule 9") != std::string::npos);
    multiact_paramgate_free(gate);
}
