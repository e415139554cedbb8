// api_eval.cpp — the C API of multiact.hpp for the T2M evaluator and its
// measures (implementation: src/eval/). Every entry point runs through guarded().
#include "api/guard.h"
#include "api/internal.h"

using namespace multiact;

extern "C" multiact_evaluator* multiact_evaluator_load(const char* path, const multiact_model_params* params,
                                                       multiact_error* err) {
    return guarded_new<multiact_evaluator>(err, "multiact_evaluator_load", [&](multiact_evaluator** out) {
        return impl::evaluator_load(path, params ? *params : multiact_model_default_params(), out, err);
    });
}

extern "C" void multiact_evaluator_free(multiact_evaluator* ev) { impl::evaluator_free(ev); }

extern "C" int32_t multiact_evaluator_embed_dim(const multiact_evaluator* ev) { return impl::evaluator_embed_dim(ev); }

extern "C" multiact_status multiact_eval_text_embedding(multiact_evaluator* ev, const char* text, float* emb,
                                                        multiact_error* err) {
    return guarded(err, "multiact_eval_text_embedding", [&]() { return impl::eval_text_embedding(ev, text, emb, err); });
}

extern "C" multiact_status multiact_eval_motion_embedding(multiact_evaluator* ev, const float* features, int32_t n_frames,
                                                          float* emb, multiact_error* err) {
    return guarded(err, "multiact_eval_motion_embedding",
                   [&]() { return impl::eval_motion_embedding(ev, features, n_frames, emb, err); });
}

extern "C" multiact_status multiact_eval_text_embeddings(multiact_evaluator* ev, const char* const* texts, int32_t n,
                                                         float* emb, multiact_error* err) {
    return guarded(err, "multiact_eval_text_embeddings", [&]() { return impl::eval_text_embeddings(ev, texts, n, emb, err); });
}

extern "C" multiact_status multiact_eval_motion_embeddings(multiact_evaluator* ev, const float* features, int32_t n,
                                                           int32_t n_frames, float* emb, multiact_error* err) {
    return guarded(err, "multiact_eval_motion_embeddings",
                   [&]() { return impl::eval_motion_embeddings(ev, features, n, n_frames, emb, err); });
}

extern "C" multiact_status multiact_eval_caption_tokens(multiact_evaluator* ev, const char* text, char* out, size_t cap,
                                                        multiact_error* err) {
    return guarded(err, "multiact_eval_caption_tokens", [&]() { return impl::eval_caption_tokens(ev, text, out, cap, err); });
}

extern "C" multiact_status multiact_eval_deviation(multiact_evaluator* ev, const char* const* prompts, const float* features,
                                                   int32_t n, int32_t n_frames, multiact_deviation* out, multiact_error* err) {
    return guarded(err, "multiact_eval_deviation",
                   [&]() { return impl::eval_deviation(ev, prompts, features, n, n_frames, out, err); });
}

extern "C" multiact_status multiact_eval_matching(const float* text_emb, const float* motion_emb, int32_t n, int32_t dim,
                                                  float r_precision[3], float* mm_dist, multiact_error* err) {
    return guarded(err, "multiact_eval_matching",
                   [&]() { return impl::eval_matching(text_emb, motion_emb, n, dim, r_precision, mm_dist, err); });
}

extern "C" multiact_status multiact_eval_fid(const float* a, int32_t na, const float* b, int32_t nb, int32_t dim,
                                             double* fid, multiact_error* err) {
    return guarded(err, "multiact_eval_fid", [&]() { return impl::eval_fid(a, na, b, nb, dim, fid, err); });
}

extern "C" multiact_status multiact_eval_diversity(const float* emb, int32_t n, int32_t dim, const int32_t* idx_a,
                                                   const int32_t* idx_b, int32_t k, uint64_t seed, float* out,
                                                   multiact_error* err) {
    return guarded(err, "multiact_eval_diversity",
                   [&]() { return impl::eval_diversity(emb, n, dim, idx_a, idx_b, k, seed, out, err); });
}
