// test_api_paramgate.cpp — ParamGate rules through the public API: a caller's
// description is checked, written as a blob that loads for its model, and a
// gate made from it answers ℓ by nearest [CLS] and t̂ by thresholds as
// hand-derived here.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <unistd.h>
#include <vector>

#include "multiact.hpp"
#include "test_util.h"

namespace {

struct rules_data {
    std::vector<int32_t> layers{3, 5}, steps{48, 46}, ref_layers{3, 5, 5};
    std::vector<float> kappa{2.0f};
    std::vector<float> emb;  // [3][dim]
    std::vector<const char*> prompts{"a person walks", "someone waves", "a man jumps"};
    int32_t dim;
    explicit rules_data(int32_t d) : dim(d) {
        emb.assign((size_t)3 * d, 0.0f);
        emb[0] = 1.0f;                  // reference 0 at e0
        emb[(size_t)d + 1] = 1.0f;      // reference 1 at e1
        emb[(size_t)2 * d + 1] = 0.5f;  // reference 2 at e1 / 2
    }
    multiact_paramgate_rules view(uint64_t hash) const {
        multiact_paramgate_rules r{};
        r.model_hash = hash;
        r.token_mode = MULTIACT_TOKEN_MODE_TTS;
        r.keep_backbone = 1;
        r.eta = 20.0f;
        r.iters = 4;
        r.n_layers = (int32_t)layers.size();
        r.layers = layers.data();
        r.n_steps = (int32_t)steps.size();
        r.steps = steps.data();
        r.kappa = kappa.data();
        r.dim = dim;
        r.n_refs = 3;
        r.ref_prompts = prompts.data();
        r.ref_layers = ref_layers.data();
        r.ref_emb = emb.data();
        return r;
    }
};

}  // namespace

TEST_CASE("api paramgate rules: create answers nearest and step; write loads for its model") {
    multiact_error err{};
    multiact_model* m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
    REQUIRE_MESSAGE(m, err.message);
    multiact_model_info info{};
    REQUIRE(multiact_model_get_info(m, &info) == MULTIACT_OK);
    const rules_data d(info.text_dim);
    const multiact_paramgate_rules r = d.view(info.file_hash);

    multiact_paramgate* g = multiact_paramgate_create(&r, &err);
    REQUIRE_MESSAGE(g, err.message);
    std::vector<float> q((size_t)d.dim, 0.0f);
    q[1] = 0.8f;  // distances: ref0 sqrt(1 + 0.64), ref1 0.2, ref2 0.3
    int32_t layer = -1;
    float dist = 0;
    CHECK(multiact_paramgate_nearest(g, q.data(), &layer, &dist) == 1);
    CHECK(layer == 5);
    CHECK(dist == doctest::Approx(0.2).epsilon(1e-3));  // the references are stored as IEEE half
    CHECK(multiact_paramgate_step(g, 1.5f) == 48);      // err <= κ0 → t0
    CHECK(multiact_paramgate_step(g, 2.0f) == 48);
    CHECK(multiact_paramgate_step(g, 2.5f) == 46);
    CHECK(multiact_paramgate_nearest(nullptr, q.data(), &layer, &dist) == -1);
    multiact_paramgate_free(g);

    char dir[] = "/tmp/multiact_pg_XXXXXX";
    REQUIRE(mkdtemp(dir) != nullptr);
    const std::string path = std::string(dir) + "/gate.bin";
    REQUIRE_MESSAGE(multiact_paramgate_write(path.c_str(), &r, &err) == MULTIACT_OK, err.message);
    g = multiact_paramgate_load(path.c_str(), m, &err);
    REQUIRE_MESSAGE(g, err.message);
    multiact_paramgate_info gi{};
    REQUIRE(multiact_paramgate_get_info(g, &gi) == MULTIACT_OK);
    CHECK(gi.model_hash == info.file_hash);
    CHECK(gi.token_mode == MULTIACT_TOKEN_MODE_TTS);
    CHECK(gi.keep_backbone == 1);
    CHECK(gi.eta == 20.0f);
    CHECK(gi.iters == 4);
    CHECK(gi.n_layers == 2);
    CHECK(gi.layers[1] == 5);
    CHECK(gi.n_steps == 2);
    CHECK(gi.steps[1] == 46);
    CHECK(gi.kappa[0] == 2.0f);
    CHECK(gi.n_refs == 3);
    CHECK(gi.dim == d.dim);
    multiact_paramgate_free(g);

    // The blob of another model's hash does not load for this one.
    const multiact_paramgate_rules other = d.view(info.file_hash ^ 1);
    REQUIRE(multiact_paramgate_write(path.c_str(), &other, &err) == MULTIACT_OK);
    CHECK(multiact_paramgate_load(path.c_str(), m, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_MODEL);
    std::remove(path.c_str());
    rmdir(dir);
    multiact_model_free(m);
}

TEST_CASE("api paramgate rules: bad descriptions are errors that name the problem") {
    const rules_data d(4);
    multiact_error err{};
    multiact_paramgate_rules r = d.view(1);
    r.token_mode = (multiact_token_mode)7;
    CHECK(multiact_paramgate_create(&r, &err) == nullptr);
    CHECK(std::string(err.message).find("token mode 7") != std::string::npos);
    r = d.view(1);
    r.ref_emb = nullptr;
    CHECK(multiact_paramgate_create(&r, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    r = d.view(1);
    std::vector<int32_t> bad_layers{3, 7};  // reference 1 and 2 use 5, not in S
    r.layers = bad_layers.data();
    CHECK(multiact_paramgate_create(&r, &err) == nullptr);
    CHECK(err.status != MULTIACT_OK);
    CHECK(multiact_paramgate_write("/tmp/x.bin", nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_paramgate_create(nullptr, &err) == nullptr);
}

TEST_CASE("api multiact: the early decision scores x̂0 at t̂ - k and finishes only the winner") {
    multiact_error err{};
    multiact_model* m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
    REQUIRE_MESSAGE(m, err.message);
    multiact_evaluator* ev = multiact_evaluator_load(multiact_test::fixture("evaluator/eval_full.mact").c_str(), nullptr, &err);
    REQUIRE_MESSAGE(ev, err.message);
    multiact_model_info info{};
    REQUIRE(multiact_model_get_info(m, &info) == MULTIACT_OK);
    rules_data d(info.text_dim);
    d.layers = {4};
    d.steps = {47};
    d.ref_layers = {4, 4, 4};
    multiact_paramgate_rules r = d.view(info.file_hash);
    r.keep_backbone = 0;
    r.n_steps = 1;
    r.eta = 200.0f;  // the twins' attention is nearly uniform: a large η makes the candidates differ
    multiact_paramgate* g = multiact_paramgate_create(&r, &err);
    REQUIRE_MESSAGE(g, err.message);
    multiact_session_params sp = multiact_session_default_params();
    sp.max_batch = 4;
    sp.max_frames = 40;
    multiact_session* s = multiact_session_create(m, &sp, &err);
    REQUIRE_MESSAGE(s, err.message);
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 40;
    const char* prompt = "a person walks backward while waving his right hand";
    const uint64_t seed = 11;
    const size_t per = (size_t)40 * MULTIACT_N_FEATURES;
    std::vector<float> full(per), early(per), alone(per);
    multiact_multiact_params mp = multiact_multiact_default_params();
    CHECK(mp.early_decision == -1);  // the paper's behaviour by default
    mp.token_mode = MULTIACT_TOKEN_MODE_TTS;
    multiact_multiact_report rf{}, re{};
    REQUIRE_MESSAGE(multiact_generate_multiact(s, ev, g, prompt, seed, &gp, &mp, full.data(), nullptr, &rf, &err) == MULTIACT_OK,
                    err.message);
    CHECK(rf.early_step == -1);
    REQUIRE(rf.n_tried == 4);

    // Decided at t = 0 (k clamped): x̂0 at the last step is the motion itself
    // (the posterior at t = 0 is x̂0), so every score and the winner agree with
    // the full run, and the finished winner is the full run's motion.
    mp.early_decision = 49;
    REQUIRE_MESSAGE(multiact_generate_multiact(s, ev, g, prompt, seed, &gp, &mp, early.data(), nullptr, &re, &err) == MULTIACT_OK,
                    err.message);
    CHECK(re.early_step == 0);
    REQUIRE(re.n_tried == 4);
    for (int32_t i = 0; i < 4; i++) CHECK(re.tried[i].dual == doctest::Approx(rf.tried[i].dual).epsilon(1e-4));
    CHECK(re.winner == rf.winner);
    CHECK(re.err == doctest::Approx(rf.err).epsilon(1e-4));
    const double scale = 1 + multiact_test::max_abs(full.data(), per);
    CHECK(multiact_test::max_abs_diff(early.data(), full.data(), per) < 1e-4 * scale);

    // Decided right after the guided steps (k = 0, t = t̂ = 47): the winner is the
    // lowest err of x̂0 there, and the returned motion is that token's guided
    // generation on its own (same seed), its err the reported one.
    mp.early_decision = 0;
    REQUIRE_MESSAGE(multiact_generate_multiact(s, ev, g, prompt, seed, &gp, &mp, early.data(), nullptr, &re, &err) == MULTIACT_OK,
                    err.message);
    CHECK(re.early_step == 47);
    int32_t best = 0;
    for (int32_t i = 1; i < 4; i++)
        if (re.tried[i].dual < re.tried[best].dual) best = i;
    CHECK(re.winner == best);
    multiact_guidance_params gd = multiact_guidance_default_params();
    gd.mode = MULTIACT_MODE_FIXED;
    gd.layer = 4;
    gd.tstop = 47;
    gd.eta = 200.0f;
    gd.iters = 4;
    gd.tokens[0] = re.tried_tokens[best];
    REQUIRE(multiact_generate_guided(s, &prompt, &seed, 1, &gp, &gd, alone.data(), nullptr, &err) == MULTIACT_OK);
    CHECK(multiact_test::max_abs_diff(early.data(), alone.data(), per) < 1e-4 * (1 + multiact_test::max_abs(alone.data(), per)));
    multiact_deviation dv{};
    REQUIRE(multiact_eval_deviation(ev, &prompt, alone.data(), 1, 40, &dv, &err) == MULTIACT_OK);
    CHECK(re.err == doctest::Approx(dv.dual).epsilon(1e-4));
    MESSAGE("early decision at t = 47 picked candidate " << re.winner << ", full TTS candidate " << rf.winner);

    mp.early_decision = -2;
    CHECK(multiact_generate_multiact(s, ev, g, prompt, seed, &gp, &mp, early.data(), nullptr, &re, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("early_decision") != std::string::npos);
    multiact_session_free(s);
    multiact_paramgate_free(g);
    multiact_evaluator_free(ev);
    multiact_model_free(m);
}
