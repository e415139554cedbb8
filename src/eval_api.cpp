// eval_api.cpp — the public evaluator functions of multiact.hpp.
#include <cmath>
#include <new>
#include <string>
#include <vector>

#include "eval_metrics.h"
#include "evaluator.h"

struct ma_evaluator {
    ma::evaluator ev;
};

namespace ma {
evaluator* evaluator_of(ma_evaluator* ev) { return ev ? &ev->ev : nullptr; }
}  // namespace ma

namespace {

ma_status prepare_text(ma_evaluator* e, const char* text, ma::text_input* in, ma_error* err) {
    if (!e) return ma::fail(err, MA_ERR_INVALID_ARG, "evaluator is null");
    return ma::caption_input(*e->ev.lex, e->ev.vocab, text, in, err);
}

ma_status text_emb(ma_evaluator* e, const char* text, float* emb, ma_error* err) {
    ma::text_input in;
    ma_status st = prepare_text(e, text, &in, err);
    if (st != MA_OK) return st;
    return ma::text_embedding(&e->ev, in, emb, err);
}

}  // namespace

extern "C" {

ma_evaluator* ma_evaluator_load(const char* path, ma_model_params params, ma_error* err) {
    ma_evaluator* e = new (std::nothrow) ma_evaluator();
    if (!e) { ma::fail(err, MA_ERR_OUT_OF_MEMORY, "cannot allocate the evaluator"); return nullptr; }
    ma_status st;
    try {
        st = ma::evaluator_load(&e->ev, path, params.use_mmap != 0, params.verify_checksum != 0, err);
    } catch (const std::bad_alloc&) {
        st = ma::fail(err, MA_ERR_OUT_OF_MEMORY, "out of memory loading the evaluator");
    }
    if (st != MA_OK) {
        ma::evaluator_release(&e->ev);
        delete e;
        return nullptr;
    }
    return e;
}

void ma_evaluator_free(ma_evaluator* ev) {
    if (!ev) return;
    ma::evaluator_release(&ev->ev);
    delete ev;
}

int32_t ma_evaluator_embed_dim(const ma_evaluator* ev) { return ev ? (int32_t)ev->ev.coemb : 0; }

ma_status ma_eval_text_embedding(ma_evaluator* ev, const char* text, float* emb, ma_error* err) {
    if (!emb) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_text_embedding: emb is null");
    try {
        return text_emb(ev, text, emb, err);
    } catch (const std::bad_alloc&) {
        return ma::fail(err, MA_ERR_OUT_OF_MEMORY, "out of memory processing the caption");
    }
}

ma_status ma_eval_motion_embedding(ma_evaluator* ev, const float* features, int32_t n_frames, float* emb,
                                   ma_error* err) {
    if (!ev) return ma::fail(err, MA_ERR_INVALID_ARG, "evaluator is null");
    return ma::motion_embedding(&ev->ev, features, n_frames, emb, err);
}

ma_status ma_eval_text_embeddings(ma_evaluator* ev, const char* const* texts, int32_t n, float* emb, ma_error* err) {
    if (!ev || !texts || !emb || n < 0) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_text_embeddings: null argument or n < 0");
    for (int32_t i = 0; i < n; i++) {
        const ma_status st = ma_eval_text_embedding(ev, texts[i], emb + (size_t)i * ev->ev.coemb, err);
        if (st != MA_OK) return st;
    }
    return MA_OK;
}

ma_status ma_eval_motion_embeddings(ma_evaluator* ev, const float* features, int32_t n, int32_t n_frames, float* emb,
                                    ma_error* err) {
    if (!ev || !features || !emb || n < 0) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_motion_embeddings: null argument or n < 0");
    for (int32_t i = 0; i < n; i++) {
        const ma_status st = ma::motion_embedding(&ev->ev, features + (size_t)i * n_frames * MA_N_FEATURES, n_frames,
                                                  emb + (size_t)i * ev->ev.coemb, err);
        if (st != MA_OK) return st;
    }
    return MA_OK;
}

ma_status ma_eval_caption_tokens(ma_evaluator* ev, const char* text, char* out, size_t cap, ma_error* err) {
    if (!ev || !text || !out || cap == 0) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_caption_tokens: null argument");
    try {
        std::string s;
        for (const auto& t : ma::process_caption(*ev->ev.lex, text)) {
            if (!s.empty()) s += ' ';
            s += t.word + "/" + ma::upos_name(t.pos);
        }
        if (s.size() + 1 > cap) return ma::fail(err, MA_ERR_INVALID_ARG, "caption tokens need %zu bytes, buffer has %zu", s.size() + 1, cap);
        std::memcpy(out, s.c_str(), s.size() + 1);
        return MA_OK;
    } catch (const std::bad_alloc&) {
        return ma::fail(err, MA_ERR_OUT_OF_MEMORY, "out of memory processing the caption");
    }
}

ma_status ma_eval_deviation(ma_evaluator* ev, const char* const* prompts, const float* features, int32_t n,
                            int32_t n_frames, ma_deviation* out, ma_error* err) {
    if (!ev || !prompts || !features || !out || n < 0)
        return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_deviation: null argument or n < 0");
    const int64_t D = ev->ev.coemb;
    float m[MA_EMBED_DIM], a[MA_EMBED_DIM], b[MA_EMBED_DIM];
    try {
        for (int32_t i = 0; i < n; i++) {
            const char* p = prompts[i];
            if (!p) return ma::fail(err, MA_ERR_INVALID_ARG, "prompt %d is null", i);
            ma_status st = ma::motion_embedding(&ev->ev, features + (size_t)i * n_frames * MA_N_FEATURES, n_frames, m, err);
            if (st != MA_OK) return st;
            ma_deviation d{};
            size_t pe = 0, sb = 0;
            const char* conj = "";
            bool two = ma::split_caption(p, &pe, &sb, &conj);
            if (two) {  // both parts must hold a vocabulary word, else the prompt is scored whole
                const std::string pre(p, pe);
                ma_error e2;
                two = text_emb(ev, pre.c_str(), a, &e2) == MA_OK && text_emb(ev, p + sb, b, &e2) == MA_OK;
            }
            if (two) {
                d.n_parts = 2;
                d.prefix = (float)ma::l2_distance(a, m, D);
                d.suffix = (float)ma::l2_distance(b, m, D);
                d.dual = (float)std::sqrt((double)d.prefix * d.prefix + (double)d.suffix * d.suffix);
                std::snprintf(d.split, sizeof(d.split), "%s", conj);
                d.prefix_end = (int32_t)pe;
                d.suffix_begin = (int32_t)sb;
            } else {
                if ((st = text_emb(ev, p, a, err)) != MA_OK) return st;
                d.n_parts = 1;
                d.prefix = d.dual = (float)ma::l2_distance(a, m, D);
                d.suffix = 0;
                d.prefix_end = d.suffix_begin = (int32_t)std::strlen(p);
            }
            out[i] = d;
        }
    } catch (const std::bad_alloc&) {
        return ma::fail(err, MA_ERR_OUT_OF_MEMORY, "out of memory processing a prompt");
    }
    return MA_OK;
}

ma_status ma_eval_matching(const float* text_emb_, const float* motion_emb, int32_t n, int32_t dim,
                           float r_precision[3], float* mm_dist, ma_error* err) {
    if (!r_precision || !mm_dist) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_matching: null output");
    double r[3], mm;
    int64_t used;
    const ma_status st = ma::matching_metrics(text_emb_, motion_emb, n, dim, r, &mm, &used, err);
    if (st != MA_OK) return st;
    for (int k = 0; k < 3; k++) r_precision[k] = (float)r[k];
    *mm_dist = (float)mm;
    return MA_OK;
}

ma_status ma_eval_fid(const float* a, int32_t na, const float* b, int32_t nb, int32_t dim, double* out, ma_error* err) {
    if (!out) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_fid: null output");
    try {
        return ma::fid(a, na, b, nb, dim, out, err);
    } catch (const std::bad_alloc&) {
        return ma::fail(err, MA_ERR_OUT_OF_MEMORY, "out of memory computing FID");
    }
}

ma_status ma_eval_diversity(const float* emb, int32_t n, int32_t dim, const int32_t* idx_a, const int32_t* idx_b,
                            int32_t k, uint64_t seed, float* out, ma_error* err) {
    if (!out) return ma::fail(err, MA_ERR_INVALID_ARG, "ma_eval_diversity: null output");
    if (idx_a && idx_b) {
        double d;
        const ma_status st = ma::diversity(emb, n, dim, idx_a, idx_b, k, &d, err);
        if (st == MA_OK) *out = (float)d;
        return st;
    }
    if (k <= 0 || n < k) return ma::fail(err, MA_ERR_INVALID_ARG, "diversity: %d pairs need at least as many rows (have %d)", k, n);
    try {
        std::vector<int32_t> perm((size_t)n), ia((size_t)k), ib((size_t)k);
        uint64_t s = seed;
        auto next = [&s]() {  // splitmix64
            uint64_t z = (s += 0x9e3779b97f4a7c15ull);
            z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
            z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
            return z ^ (z >> 31);
        };
        for (int draw = 0; draw < 2; draw++) {
            for (int32_t i = 0; i < n; i++) perm[(size_t)i] = i;
            for (int32_t i = 0; i < k; i++) {
                const int32_t j = i + (int32_t)(next() % (uint64_t)(n - i));
                std::swap(perm[(size_t)i], perm[(size_t)j]);
                (draw ? ib : ia)[(size_t)i] = perm[(size_t)i];
            }
        }
        double d;
        const ma_status st = ma::diversity(emb, n, dim, ia.data(), ib.data(), k, &d, err);
        if (st == MA_OK) *out = (float)d;
        return st;
    } catch (const std::bad_alloc&) {
        return ma::fail(err, MA_ERR_OUT_OF_MEMORY, "out of memory computing diversity");
    }
}

}  // extern "C"
