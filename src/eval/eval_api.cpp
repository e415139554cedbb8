// eval_api.cpp — the evaluator behind the public handle: what the C API
// functions of src/api/api_eval.cpp call (these may throw std::bad_alloc).
#include <cmath>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "core/util.h"
#include "eval/eval_metrics.h"
#include "eval/evaluator.h"

struct multiact_evaluator {
    multiact::evaluator ev;
};

namespace multiact {
evaluator* evaluator_of(multiact_evaluator* ev) { return ev ? &ev->ev : nullptr; }
}  // namespace multiact

namespace {

multiact_status prepare_text(multiact_evaluator* e, const char* text, multiact::text_input* in, multiact_error* err) {
    if (!e) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "evaluator is null");
    return multiact::caption_input(*e->ev.lex, e->ev.vocab, text, in, err);
}

multiact_status text_emb(multiact_evaluator* e, const char* text, float* emb, multiact_error* err) {
    multiact::text_input in;
    multiact_status st = prepare_text(e, text, &in, err);
    if (st != MULTIACT_OK) return st;
    return multiact::text_embedding(&e->ev, in, emb, err);
}

}  // namespace

namespace multiact {
namespace impl {

void evaluator_free(multiact_evaluator* ev) {
    if (!ev) return;
    multiact::evaluator_release(&ev->ev);
    delete ev;
}

multiact_status evaluator_load(const char* path, const multiact_model_params& params, multiact_evaluator** out,
                               multiact_error* err) {
    if (!path) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_evaluator_load: path is null");
    std::unique_ptr<multiact_evaluator, void (*)(multiact_evaluator*)> e(new multiact_evaluator(), evaluator_free);
    const multiact_status st = multiact::evaluator_load(&e->ev, path, params.use_mmap != 0, params.verify_checksum != 0, err);
    if (st != MULTIACT_OK) return st;
    *out = e.release();
    return MULTIACT_OK;
}


int32_t evaluator_embed_dim(const multiact_evaluator* ev) { return ev ? (int32_t)ev->ev.coemb : 0; }

multiact_status eval_text_embedding(multiact_evaluator* ev, const char* text, float* emb, multiact_error* err) {
    if (!emb) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_text_embedding: emb is null");
    return text_emb(ev, text, emb, err);
}

multiact_status eval_motion_embedding(multiact_evaluator* ev, const float* features, int32_t n_frames, float* emb,
                                   multiact_error* err) {
    if (!ev) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "evaluator is null");
    return multiact::motion_embedding(&ev->ev, features, n_frames, emb, err);
}

multiact_status eval_text_embeddings(multiact_evaluator* ev, const char* const* texts, int32_t n, float* emb, multiact_error* err) {
    if (!ev || !texts || !emb || n < 0) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_text_embeddings: null argument or n < 0");
    for (int32_t i = 0; i < n; i++) {
        const multiact_status st = eval_text_embedding(ev, texts[i], emb + (size_t)i * ev->ev.coemb, err);
        if (st != MULTIACT_OK) return st;
    }
    return MULTIACT_OK;
}

multiact_status eval_motion_embeddings(multiact_evaluator* ev, const float* features, int32_t n, int32_t n_frames, float* emb,
                                    multiact_error* err) {
    if (!ev || !features || !emb || n < 0) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_motion_embeddings: null argument or n < 0");
    for (int32_t i = 0; i < n; i++) {
        const multiact_status st = multiact::motion_embedding(&ev->ev, features + (size_t)i * n_frames * MULTIACT_N_FEATURES, n_frames,
                                                  emb + (size_t)i * ev->ev.coemb, err);
        if (st != MULTIACT_OK) return st;
    }
    return MULTIACT_OK;
}

multiact_status eval_caption_tokens(multiact_evaluator* ev, const char* text, char* out, size_t cap, multiact_error* err) {
    if (!ev || !text || !out || cap == 0) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_caption_tokens: null argument");
    std::string s;
    for (const auto& t : multiact::process_caption(*ev->ev.lex, text)) {
        if (!s.empty()) s += ' ';
        s += t.word + "/" + multiact::upos_name(t.pos);
    }
    if (s.size() + 1 > cap) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "caption tokens need %zu bytes, buffer has %zu", s.size() + 1, cap);
    std::memcpy(out, s.c_str(), s.size() + 1);
    return MULTIACT_OK;
}

multiact_status eval_deviation(multiact_evaluator* ev, const char* const* prompts, const float* features, int32_t n,
                            int32_t n_frames, multiact_deviation* out, multiact_error* err) {
    if (!ev || !prompts || !features || !out || n < 0)
        return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_deviation: null argument or n < 0");
    const int64_t D = ev->ev.coemb;
    float m[MULTIACT_EMBED_DIM], a[MULTIACT_EMBED_DIM], b[MULTIACT_EMBED_DIM];
    for (int32_t i = 0; i < n; i++) {
        const char* p = prompts[i];
        if (!p) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "prompt %d is null", i);
        multiact_status st = multiact::motion_embedding(&ev->ev, features + (size_t)i * n_frames * MULTIACT_N_FEATURES, n_frames, m, err);
        if (st != MULTIACT_OK) return st;
        multiact_deviation d{};
        size_t pe = 0, sb = 0;
        const char* conj = "";
        bool two = multiact::split_caption(p, &pe, &sb, &conj);
        if (two) {  // both parts must hold a vocabulary word, else the prompt is scored whole
            const std::string pre(p, pe);
            multiact_error e2;
            two = text_emb(ev, pre.c_str(), a, &e2) == MULTIACT_OK && text_emb(ev, p + sb, b, &e2) == MULTIACT_OK;
        }
        if (two) {
            d.n_parts = 2;
            d.prefix = (float)multiact::l2_distance(a, m, D);
            d.suffix = (float)multiact::l2_distance(b, m, D);
            d.dual = (float)std::sqrt((double)d.prefix * d.prefix + (double)d.suffix * d.suffix);
            std::snprintf(d.split, sizeof(d.split), "%s", conj);
            d.prefix_end = (int32_t)pe;
            d.suffix_begin = (int32_t)sb;
        } else {
            if ((st = text_emb(ev, p, a, err)) != MULTIACT_OK) return st;
            d.n_parts = 1;
            d.prefix = d.dual = (float)multiact::l2_distance(a, m, D);
            d.suffix = 0;
            d.prefix_end = d.suffix_begin = (int32_t)std::strlen(p);
        }
        out[i] = d;
    }
    return MULTIACT_OK;
}

multiact_status eval_matching(const float* text_emb_, const float* motion_emb, int32_t n, int32_t dim,
                           float r_precision[3], float* mm_dist, multiact_error* err) {
    if (!r_precision || !mm_dist) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_matching: null output");
    double r[3], mm;
    int64_t used;
    const multiact_status st = multiact::matching_metrics(text_emb_, motion_emb, n, dim, r, &mm, &used, err);
    if (st != MULTIACT_OK) return st;
    for (int k = 0; k < 3; k++) r_precision[k] = (float)r[k];
    *mm_dist = (float)mm;
    return MULTIACT_OK;
}

multiact_status eval_fid(const float* a, int32_t na, const float* b, int32_t nb, int32_t dim, double* out, multiact_error* err) {
    if (!out) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_fid: null output");
    return multiact::fid(a, na, b, nb, dim, out, err);
}

multiact_status eval_diversity(const float* emb, int32_t n, int32_t dim, const int32_t* idx_a, const int32_t* idx_b,
                            int32_t k, uint64_t seed, float* out, multiact_error* err) {
    if (!out) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_eval_diversity: null output");
    if (idx_a && idx_b) {
        double d;
        const multiact_status st = multiact::diversity(emb, n, dim, idx_a, idx_b, k, &d, err);
        if (st == MULTIACT_OK) *out = (float)d;
        return st;
    }
    if (k <= 0 || n < k) return multiact::fail(err, MULTIACT_ERR_INVALID_ARG, "diversity: %d pairs need at least as many rows (have %d)", k, n);
    std::vector<int32_t> perm((size_t)n), ia((size_t)k), ib((size_t)k);
    uint64_t s = seed;
    auto next = [&s]() { return multiact::splitmix64_next(&s); };
    for (int draw = 0; draw < 2; draw++) {
        for (int32_t i = 0; i < n; i++) perm[(size_t)i] = i;
        for (int32_t i = 0; i < k; i++) {
            const int32_t j = i + (int32_t)(next() % (uint64_t)(n - i));
            std::swap(perm[(size_t)i], perm[(size_t)j]);
            (draw ? ib : ia)[(size_t)i] = perm[(size_t)i];
        }
    }
    double d;
    const multiact_status st = multiact::diversity(emb, n, dim, ia.data(), ib.data(), k, &d, err);
    if (st == MULTIACT_OK) *out = (float)d;
    return st;
}

}  // namespace impl
}  // namespace multiact
