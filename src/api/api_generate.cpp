// api_generate.cpp — the C API of multiact.hpp for generation: plain (CFG
// backbone) and attention-guided. Every entry point runs through guarded().
#include "api/guard.h"
#include "model/model.h"

using namespace multiact;

extern "C" multiact_generate_params multiact_generate_default_params(void) {
    multiact_generate_params p{};
    p.n_frames = 120;
    p.guidance_scale = 2.5f;
    p.noise = nullptr;
    p.progress = nullptr;
    p.progress_user = nullptr;
    p.attention_layer = 5;
    p.attention = nullptr;
    p.attention_user = nullptr;
    return p;
}

extern "C" multiact_guidance_params multiact_guidance_default_params(void) {
    multiact_guidance_params g{};
    g.mode = MULTIACT_MODE_BACKBONE;
    g.layer = 5;
    g.tstop = 47;
    g.n_tokens = 1;
    for (int i = 0; i < MULTIACT_MAX_GUIDED_TOKENS; i++) g.tokens[i] = 1;
    g.word = nullptr;
    g.sample_tokens = nullptr;
    g.eta = 0.02f;
    g.iters = 18;
    g.aande_scale = 20.0f;
    g.aande_steps = 25;
    g.aande_refine = 20;
    g.step_rule = MULTIACT_STEP_RAW;
    return g;
}

extern "C" multiact_status multiact_generate(multiact_session* session, const char* const* prompts, const uint64_t* seeds,
                                             int32_t n, const multiact_generate_params* params, float* features,
                                             float* joints, multiact_error* err) {
    return guarded(err, "multiact_generate", [&]() {
        const multiact_generate_params gp = params ? *params : multiact_generate_default_params();
        if (!gp.attention) return generate_run(session, prompts, seeds, n, &gp, nullptr, features, joints, err);
        const multiact_guidance_params gd = multiact_guidance_default_params();  // the backbone, with the export
        return generate_guided(session, prompts, seeds, n, &gp, &gd, features, joints, err);
    });
}

extern "C" multiact_status multiact_generate_guided(multiact_session* session, const char* const* prompts,
                                                    const uint64_t* seeds, int32_t n, const multiact_generate_params* params,
                                                    const multiact_guidance_params* guidance, float* features, float* joints,
                                                    multiact_error* err) {
    return guarded(err, "multiact_generate_guided", [&]() {
        const multiact_generate_params gp = params ? *params : multiact_generate_default_params();
        const multiact_guidance_params gd = guidance ? *guidance : multiact_guidance_default_params();
        return generate_guided(session, prompts, seeds, n, &gp, &gd, features, joints, err);
    });
}
