// test_determinism.cpp — whole generations (DistilBERT, 50-step CFG sampler,
// MultiAct and A&E* guidance with its backward pass, joints) give the same
// bytes with every usable backend: the scalar oracle, AVX2, AVX-512 (+VNNI),
// NEON (docs/determinism.md). The backend is switched with isa::force_backend,
// the in-process twin of MULTIACT_KERNELS.
#include <doctest/doctest.h>

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "cpu/isa.h"
#include "multiact.hpp"
#include "test_util.h"

namespace {

namespace isa = multiact::isa;

struct outputs {
    std::vector<float> feats, joints;
};

// One generation with backend b in use from model load to the last step.
outputs generate_with(const isa::backend& b, const char* model, const multiact_guidance_params& g, int frames) {
    isa::force_backend(b);
    outputs o;
    multiact_error err{};
    multiact_model* m = multiact_model_load(multiact_test::fixture(std::string("mdm/") + model).c_str(), nullptr, &err);
    REQUIRE_MESSAGE(m != nullptr, err.message);
    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = 2;
    sp.max_batch = 2;
    sp.max_frames = frames;
    sp.max_guided_layer = 7;
    multiact_session* s = multiact_session_create(m, &sp, &err);
    REQUIRE_MESSAGE(s != nullptr, err.message);
    const char* prompts[2] = {"a person walks backward while waving his right hand", "someone jumps and claps"};
    const uint64_t seeds[2] = {10, 77};
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = frames;
    o.feats.assign((size_t)2 * frames * MULTIACT_N_FEATURES, 0.0f);
    o.joints.assign((size_t)2 * frames * MULTIACT_N_JOINTS * 3, 0.0f);
    const multiact_status st = multiact_generate_guided(s, prompts, seeds, 2, &gp, &g, o.feats.data(), o.joints.data(), &err);
    multiact_session_free(s);
    multiact_model_free(m);
    isa::force_backend(isa::pick(std::getenv("MULTIACT_KERNELS")));
    REQUIRE_MESSAGE(st == MULTIACT_OK, err.message);
    return o;
}

bool same(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

void every_backend_equals_scalar(const char* model, const multiact_guidance_params& g, int frames) {
    const isa::backend* u[isa::kMaxBackends];
    const int n = isa::usable_backends(u);
    const outputs ref = generate_with(*u[0], model, g, frames);
    for (int i = 1; i < n; i++) {
        const std::string name = u[i]->name;
        CAPTURE(name);
        const outputs o = generate_with(*u[i], model, g, frames);
        double d = multiact_test::max_abs_diff(o.feats.data(), ref.feats.data(), ref.feats.size());
        MESSAGE(std::string(model) << " " << std::string(u[i]->name) << " vs scalar: max |diff| " << d);
        CHECK(same(o.feats, ref.feats));
        CHECK(same(o.joints, ref.joints));
    }
    if (n == 1) MESSAGE("only the scalar backend is usable here");
}

}  // namespace

TEST_CASE("determinism: every backend gives the bytes of the scalar oracle (f32 twin, backbone and MultiAct)") {
    multiact_guidance_params g = multiact_guidance_default_params();
    every_backend_equals_scalar("small_f32.mact", g, 24);
    g.mode = MULTIACT_MODE_FIXED;
    g.layer = 4;
    g.tstop = 46;
    g.tokens[0] = 4;
    g.eta = 50.0f;
    every_backend_equals_scalar("small_f32.mact", g, 24);
}

TEST_CASE("determinism: every backend gives the bytes of the scalar oracle (A&E*; the conv-encoder twin)") {
    multiact_guidance_params g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_AANDE;
    g.tokens[0] = 4;
    g.aande_scale = 2.0f;
    g.aande_steps = 3;
    g.aande_refine = 3;
    every_backend_equals_scalar("small_f32.mact", g, 16);
    multiact_guidance_params b = multiact_guidance_default_params();
    every_backend_equals_scalar("conv_small.mact", b, 16);
}
