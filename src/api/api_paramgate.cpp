// api_paramgate.cpp — the C API of multiact.hpp for action-detail tokens and
// ParamGate rules (implementation: src/paramgate/). Every entry point runs
// through guarded(); generation with the evaluator is in api_multiact.cpp.
#include "api/guard.h"
#include "api/internal.h"
#include "paramgate/paramgate.h"

using namespace multiact;

extern "C" const char* multiact_token_class_name(multiact_token_class cls) { return impl::token_class_name(cls); }

extern "C" multiact_status multiact_action_tokens(const multiact_model* model, const char* prompt, multiact_action_token* out,
                                                  int32_t max_out, int32_t* n_out, multiact_error* err) {
    return guarded(err, "multiact_action_tokens", [&]() { return impl::action_tokens(model, prompt, out, max_out, n_out, err); });
}

extern "C" multiact_status multiact_prompt_word_classes(const multiact_model* model, const char* prompt,
                                                        multiact_action_token* out, int32_t max_out, int32_t* n_out,
                                                        multiact_error* err) {
    return guarded(err, "multiact_prompt_word_classes",
                   [&]() { return impl::prompt_word_classes(model, prompt, out, max_out, n_out, err); });
}

extern "C" multiact_paramgate* multiact_paramgate_load(const char* path, const multiact_model* model, multiact_error* err) {
    return guarded_new<multiact_paramgate>(err, "multiact_paramgate_load", [&](multiact_paramgate** out) {
        return impl::paramgate_load(path, model, out, err);
    });
}

extern "C" multiact_paramgate* multiact_paramgate_create(const multiact_paramgate_rules* rules, multiact_error* err) {
    return guarded_new<multiact_paramgate>(err, "multiact_paramgate_create", [&](multiact_paramgate** out) {
        return impl::paramgate_create(rules, out, err);
    });
}

extern "C" void multiact_paramgate_free(multiact_paramgate* gate) { delete gate; }

extern "C" multiact_status multiact_paramgate_write(const char* path, const multiact_paramgate_rules* rules,
                                                    multiact_error* err) {
    return guarded(err, "multiact_paramgate_write", [&]() { return impl::paramgate_write(path, rules, err); });
}

extern "C" multiact_status multiact_paramgate_get_info(const multiact_paramgate* gate, multiact_paramgate_info* info) {
    return impl::paramgate_get_info(gate, info);
}

extern "C" int32_t multiact_paramgate_step(const multiact_paramgate* gate, float backbone_err) {
    return impl::paramgate_step(gate, backbone_err);
}

extern "C" int32_t multiact_paramgate_nearest(const multiact_paramgate* gate, const float* cls, int32_t* layer, float* dist) {
    return impl::paramgate_nearest(gate, cls, layer, dist);
}

extern "C" multiact_status multiact_paramgate_choose(multiact_session* session, const multiact_paramgate* gate,
                                                     const char* prompt, float backbone_err, uint64_t seed,
                                                     int32_t max_candidates, multiact_paramgate_choice* out,
                                                     multiact_error* err) {
    return guarded(err, "multiact_paramgate_choose", [&]() {
        return impl::paramgate_choose(session, gate, prompt, backbone_err, seed, max_candidates, out, err);
    });
}

extern "C" multiact_multiact_params multiact_multiact_default_params(void) {
    multiact_multiact_params p{};
    p.token_mode = MULTIACT_TOKEN_MODE_GATE;
    p.keep_backbone = 0;
    p.max_candidates = 4;
    p.early_decision = -1;
    p.step_rule = MULTIACT_STEP_GATE;
    return p;
}
