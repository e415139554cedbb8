// paramgate_eval.cpp — ma_generate_multiact: MultiAct generation scored by
// the T2M evaluator (the dual MM-dist of multiact.md §3). Kept apart from
// paramgate_api.cpp so the rest of ParamGate links without the evaluator.
#include "paramgate.h"

namespace {

ma_status eval_scorer(void* user, const char* const* prompts, const float* features, int32_t n, int32_t n_frames,
                      ma_deviation* out, ma_error* err) {
    return ma_eval_deviation(static_cast<ma_evaluator*>(user), prompts, features, n, n_frames, out, err);
}

}  // namespace

extern "C" ma_status ma_generate_multiact(ma_session* session, ma_evaluator* evaluator, const ma_paramgate* gate,
                                          const char* prompt, uint64_t seed, const ma_generate_params* params,
                                          const ma_multiact_params* mp, float* features, float* joints,
                                          ma_multiact_report* report, ma_error* err) {
    if (!evaluator) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_generate_multiact: null evaluator");
    ma::deviation_scorer sc;
    sc.fn = eval_scorer;
    sc.user = evaluator;
    return ma::generate_multiact(session, sc, gate, prompt, seed, params, mp, features, joints, report, err);
}
