// internal.h — the implementations behind the C API that live in other parts
// (eval/eval_api.cpp, paramgate/paramgate_api.cpp), in namespace multiact::impl.
// They check their arguments and may throw std::bad_alloc: only the guarded
// extern "C" functions of src/api/ call them.
#pragma once

#include "core/common.h"

namespace multiact {

struct deviation_scorer;

namespace impl {

// ---------------------------------------------------------------- evaluator
void            evaluator_free(multiact_evaluator* ev);
multiact_status evaluator_load(const char* path, const multiact_model_params& params, multiact_evaluator** out,
                               multiact_error* err);
int32_t         evaluator_embed_dim(const multiact_evaluator* ev);
multiact_status eval_text_embedding(multiact_evaluator* ev, const char* text, float* emb, multiact_error* err);
multiact_status eval_motion_embedding(multiact_evaluator* ev, const float* features, int32_t n_frames, float* emb,
                                      multiact_error* err);
multiact_status eval_text_embeddings(multiact_evaluator* ev, const char* const* texts, int32_t n, float* emb,
                                     multiact_error* err);
multiact_status eval_motion_embeddings(multiact_evaluator* ev, const float* features, int32_t n, int32_t n_frames,
                                       float* emb, multiact_error* err);
multiact_status eval_caption_tokens(multiact_evaluator* ev, const char* text, char* out, size_t cap, multiact_error* err);
multiact_status eval_deviation(multiact_evaluator* ev, const char* const* prompts, const float* features, int32_t n,
                               int32_t n_frames, multiact_deviation* out, multiact_error* err);
multiact_status eval_matching(const float* text_emb, const float* motion_emb, int32_t n, int32_t dim, float r_precision[3],
                              float* mm_dist, multiact_error* err);
multiact_status eval_fid(const float* a, int32_t na, const float* b, int32_t nb, int32_t dim, double* fid,
                         multiact_error* err);
multiact_status eval_diversity(const float* emb, int32_t n, int32_t dim, const int32_t* idx_a, const int32_t* idx_b,
                               int32_t k, uint64_t seed, float* out, multiact_error* err);

// ---------------------------------------------------------------- paramgate
const char*     token_class_name(multiact_token_class cls);
multiact_status action_tokens(const multiact_model* model, const char* prompt, multiact_action_token* out, int32_t max_out,
                              int32_t* n_out, multiact_error* err);
multiact_status prompt_word_classes(const multiact_model* model, const char* prompt, multiact_action_token* out,
                                    int32_t max_out, int32_t* n_out, multiact_error* err);
multiact_status paramgate_load(const char* path, const multiact_model* model, multiact_paramgate** out, multiact_error* err);
multiact_status paramgate_create(const multiact_paramgate_rules* rules, multiact_paramgate** out, multiact_error* err);
multiact_status paramgate_write(const char* path, const multiact_paramgate_rules* rules, multiact_error* err);
multiact_status paramgate_get_info(const multiact_paramgate* gate, multiact_paramgate_info* info);
int32_t         paramgate_step(const multiact_paramgate* gate, float backbone_err);
int32_t         paramgate_nearest(const multiact_paramgate* gate, const float* cls, int32_t* layer, float* dist);
multiact_status paramgate_choose(multiact_session* session, const multiact_paramgate* gate, const char* prompt,
                                 float backbone_err, uint64_t seed, int32_t max_candidates, multiact_paramgate_choice* out,
                                 multiact_error* err);

}  // namespace impl
}  // namespace multiact
