// api_multiact.cpp — multiact_generate_multiact: MultiAct generation scored by
// the T2M evaluator (the dual MM-dist of docs/paramgate.md). Apart from
// api_paramgate.cpp so the rest of ParamGate links without the evaluator.
#include "api/guard.h"
#include "api/internal.h"
#include "paramgate/paramgate.h"

namespace {

multiact_status eval_scorer(void* user, const char* const* prompts, const float* features, int32_t n, int32_t n_frames,
                            multiact_deviation* out, multiact_error* err) {
    return multiact::impl::eval_deviation(static_cast<multiact_evaluator*>(user), prompts, features, n, n_frames, out, err);
}

}  // namespace

extern "C" multiact_status multiact_generate_multiact(multiact_session* session, multiact_evaluator* evaluator,
                                                      const multiact_paramgate* gate, const char* prompt, uint64_t seed,
                                                      const multiact_generate_params* params,
                                                      const multiact_multiact_params* mp, float* features, float* joints,
                                                      multiact_multiact_report* report, multiact_error* err) {
    return multiact::guarded(err, "multiact_generate_multiact", [&]() {
        if (!evaluator) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_multiact: null evaluator");
        const multiact_generate_params gp = params ? *params : multiact_generate_default_params();
        multiact::deviation_scorer sc;
        sc.fn = eval_scorer;
        sc.user = evaluator;
        return multiact::generate_multiact(session, sc, gate, prompt, seed, &gp, mp, features, joints, report, err);
    });
}
