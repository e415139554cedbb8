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
