// model.cpp — loading a model, sessions and their arenas, tokenizing, and the
// generation loop every mode builds on (the C API over it is in src/api/).
#include <cmath>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "core/util.h"
#include "guide/guidance.h"
#include "guide/tweights.h"
#include "model/model.h"
#include "model/motion.h"
#include "core/rng.h"
#include "model/sampler.h"

using namespace multiact;

namespace {

uint64_t container_hash(const mact_file& f) {
    uint8_t b[12];
    const uint32_t crc = f.checksum();
    const uint64_t size = f.file_size();
    for (int i = 0; i < 4; i++) b[i] = (uint8_t)(crc >> (8 * i));
    for (int i = 0; i < 8; i++) b[4 + i] = (uint8_t)(size >> (8 * i));
    return fnv1a64(FNV1A64_BASIS, b, sizeof(b));
}

multiact_status load_into(multiact_model* m, const char* path, const multiact_model_params& params, multiact_error* err) {
    if (params.compute != MULTIACT_COMPUTE_STORAGE && params.compute != MULTIACT_COMPUTE_BF16)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "multiact_model_params.compute = %d: expected MULTIACT_COMPUTE_STORAGE (0) or MULTIACT_COMPUTE_BF16 (1)",
                    (int)params.compute);
    multiact_status st = m->file.open(path, params.use_mmap != 0, params.verify_checksum != 0, err);
    if (st != MULTIACT_OK) return st;
    const mact_file& f = m->file;
    if ((st = f.get_str("general.architecture", &m->architecture, err)) != MULTIACT_OK) return st;
    if (m->architecture != "mdm_trans_dec")
        return fail(err, MULTIACT_ERR_MODEL, "%s: general.architecture is '%s', expected 'mdm_trans_dec'", path,
                    m->architecture.c_str());
    std::vector<std::string> vocab;
    if ((st = f.get_str_array("tokenizer.vocab", &vocab, err)) != MULTIACT_OK) return st;
    if ((st = m->tok.init(vocab, err)) != MULTIACT_OK) return st;
    if ((st = bert_load(f, "bert.", &m->bert, err)) != MULTIACT_OK) return st;
    if ((st = mdm_load(f, "mdm.", &m->mdm, err, params.compute)) != MULTIACT_OK) return st;
    if (m->mdm.hp.text_dim != m->bert.hp.dim)
        return fail(err, MULTIACT_ERR_MODEL, "mdm.text_dim %d differs from bert.dim %d", (int)m->mdm.hp.text_dim,
                    (int)m->bert.hp.dim);
    if (m->tok.vocab_size() != m->bert.hp.vocab_size)
        return fail(err, MULTIACT_ERR_MODEL, "tokenizer.vocab has %d entries, bert.vocab_size is %d", (int)m->tok.vocab_size(),
                    (int)m->bert.hp.vocab_size);
    if ((st = f.get_f32_array("motion.mean", MULTIACT_N_FEATURES, &m->mean, err)) != MULTIACT_OK) return st;
    if ((st = f.get_f32_array("motion.std", MULTIACT_N_FEATURES, &m->std, err)) != MULTIACT_OK) return st;
    if ((st = schedule_cosine(m->mdm.hp.diffusion_steps, &m->sched, err)) != MULTIACT_OK) return st;
    m->weight_type = m->mdm.layers[0].lin1.typ;
    m->file_hash = container_hash(f);
    // Packing read the step loop's matrices: give every page back. What a run
    // reads faults in again; the packed matrices' sources never do (docs/memory.md).
    f.release_pages(f.base(), (size_t)f.file_size());
    return MULTIACT_OK;
}

// Hands back the mapped pages of every MDM matrix that has a packed copy: the
// step loop and the guidance forward read the copy (tweights_build, at a session's first
// guided call, reads the source once).
void release_packed_sources(const multiact_model& m) {
    auto drop = [&](const weight& W, const void* packed) {
        if (packed && W.data) m.file.release_pages(W.data, (size_t)(W.rows * row_bytes(W.typ, W.cols)));
    };
    for (int l = 0; l < m.mdm.hp.n_layers; l++) {
        const mdm_layer& L = m.mdm.layers[l];
        drop(L.sa_qkv, L.pk_sa_qkv);
        drop(L.sa_out, L.pk_sa_out);
        drop(L.ca_q, L.pk_ca_q);
        drop(L.ca_out, L.pk_ca_out);
        drop(L.lin1, L.pk_lin1);
        drop(L.lin2, L.pk_lin2);
    }
    drop(m.mdm.output, m.mdm.pk_output);
}

// Copies draw `draw` of every sample: injected noise or the Philox stream of its seed.
struct run_ctx {
    multiact_session* s = nullptr;
    const multiact_generate_params* gp = nullptr;
    const uint64_t* seeds = nullptr;
    const generate_hook* hook = nullptr;
    generate_state g;
    mdm_text text;
    int64_t per_sample = 0;  // T * 263
};

multiact_status noise_cb(void* user, int32_t draw, float* out, multiact_error*) {
    run_ctx& c = *static_cast<run_ctx*>(user);
    const int32_t steps = c.s->model->sched.steps;
    for (int32_t b = 0; b < c.g.B; b++) {
        float* o = out + (size_t)b * c.per_sample;
        if (c.gp->noise) {
            const float* src = c.gp->noise + ((size_t)b * (1 + steps) + (size_t)draw) * c.per_sample;
            std::memcpy(o, src, (size_t)c.per_sample * sizeof(float));
        } else {
            rng_normal_par(c.s->pool, c.seeds[b], (uint32_t)draw, c.per_sample, o);
        }
    }
    return MULTIACT_OK;
}

multiact_status denoise_cb(void* user, int32_t t, const float* x_t, float* x0, multiact_error* err) {
    run_ctx& c = *static_cast<run_ctx*>(user);
    multiact_session* s = c.s;
    s->scratch.reset();
    mdm_step st;
    st.B = c.g.B;
    st.T = c.g.T;
    st.t = t;
    st.branches = MDM_CFG;
    st.guidance = c.g.guidance;
    st.x_t = x_t;
    st.x0 = x0;
    st.text = &c.text;
    return mdm_denoise(s->model->mdm, s->pool, &s->scratch, st, err);
}

multiact_status pre_step_cb(void* user, int32_t t, float* x_t, multiact_error* err) {
    run_ctx& c = *static_cast<run_ctx*>(user);
    c.s->scratch.reset();
    return c.hook->pre_step(c.hook->user, c.g, t, x_t, err);
}

// Tokenizes the prompts into keep: ids/mask padded to the longest, returns N.
multiact_status tokenize_batch(multiact_session* s, const char* const* prompts, int32_t n, int32_t** ids_out, uint8_t** mask_out,
                         uint8_t** pad_out, int32_t** n_ids_out, int32_t* N_out, multiact_error* err) {
    const multiact_model* m = s->model;
    const int32_t maxt = s->params.max_tokens;
    int32_t* raw = s->keep.alloc_n<int32_t>((size_t)n * maxt);
    int32_t* n_ids = s->keep.alloc_n<int32_t>((size_t)n);
    if (!raw || !n_ids) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "session arena too small for %d prompts", (int)n);
    int32_t N = 0;
    for (int32_t b = 0; b < n; b++) {
        if (!prompts[b]) return fail(err, MULTIACT_ERR_INVALID_ARG, "prompt %d is null", (int)b);
        multiact_status st = m->tok.encode(prompts[b], raw + (size_t)b * maxt, nullptr, maxt, &n_ids[b], err);
        if (st != MULTIACT_OK) return st;
        if (n_ids[b] > N) N = n_ids[b];
    }
    int32_t* ids = s->keep.alloc_n<int32_t>((size_t)n * N);
    uint8_t* mask = s->keep.alloc_n<uint8_t>((size_t)n * N);
    uint8_t* pad = s->keep.alloc_n<uint8_t>((size_t)n * N);
    if (!ids || !mask || !pad) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "session arena too small for %d prompts", (int)n);
    for (int32_t b = 0; b < n; b++)
        for (int32_t i = 0; i < N; i++) {
            const bool real = i < n_ids[b];
            ids[(size_t)b * N + i] = real ? raw[(size_t)b * maxt + i] : m->tok.id_pad();
            mask[(size_t)b * N + i] = real ? 1 : 0;
            pad[(size_t)b * N + i] = real ? 0 : 1;
        }
    *ids_out = ids;
    *mask_out = mask;
    *pad_out = pad;
    *n_ids_out = n_ids;
    *N_out = N;
    return MULTIACT_OK;
}

}  // namespace

// ================================================================ model

namespace multiact {

multiact_status model_load(const char* path, const multiact_model_params& params, multiact_model** out, multiact_error* err) {
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_model_load: path is null");
    std::unique_ptr<multiact_model> m(new multiact_model());
    const multiact_status st = load_into(m.get(), path, params, err);
    if (st != MULTIACT_OK) return st;
    *out = m.release();
    return MULTIACT_OK;
}

void model_info(const multiact_model& model, multiact_model_info* info) {
    *info = multiact_model_info{};
    std::snprintf(info->architecture, sizeof(info->architecture), "%s", model.architecture.c_str());
    std::snprintf(info->weight_type, sizeof(info->weight_type), "%s", type_name(model.weight_type));
    const mdm_hparams& h = model.mdm.hp;
    info->latent_dim = h.latent_dim;
    info->n_layers = h.n_layers;
    info->n_heads = h.n_heads;
    info->ff_size = h.ff_size;
    info->text_dim = model.bert.hp.dim;
    info->text_layers = model.bert.hp.n_layers;
    info->text_heads = model.bert.hp.n_heads;
    info->text_ff = model.bert.hp.hidden_dim;
    info->vocab_size = model.bert.hp.vocab_size;
    info->max_positions = model.bert.hp.max_positions;
    info->diffusion_steps = h.diffusion_steps;
    info->weights_bytes = model.file.data_size();
    info->file_hash = model.file_hash;
    info->compute = model.mdm.hp.compute;
}

// ================================================================ text

multiact_status tokenize(const multiact_model* model, const char* text, int32_t* ids, int32_t* word_index, int32_t max_ids,
                         int32_t* n_ids, multiact_error* err) {
    if (!model || !text || !n_ids) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_tokenize: null model, text or n_ids");
    if (max_ids < 0 || (max_ids > 0 && !ids)) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_tokenize: ids is null or max_ids < 0");
    const int32_t positions = model->bert.hp.max_positions;
    const int32_t limit = max_ids < positions ? max_ids : positions;
    multiact_status st = model->tok.encode(text, ids, word_index, limit, n_ids, err);
    if (st == MULTIACT_ERR_TEXT && *n_ids > positions && positions <= max_ids)
        return fail(err, MULTIACT_ERR_TEXT, "prompt has %d tokens, the model reads at most %d", (int)*n_ids, (int)positions);
    return st;
}

multiact_status find_word(const multiact_model* model, const char* prompt, const char* word, int32_t* token_index,
                          multiact_error* err) {
    if (!model || !prompt || !word || !token_index)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_find_word: null model, prompt, word or token_index");
    *token_index = -1;
    std::vector<int32_t> ids, widx, w, wi;
    multiact_status st = model->tok.encode(std::string(prompt), true, &ids, &widx, err);
    if (st != MULTIACT_OK) return st;
    if ((st = model->tok.encode(std::string(word), false, &w, &wi, err)) != MULTIACT_OK) return st;
    if (w.empty()) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_find_word: '%s' holds no word", word);
    for (size_t j = 1; j < wi.size(); j++)
        if (wi[j] != wi[0]) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_find_word: '%s' is more than one word", word);
    const size_t n = ids.size(), k = w.size();
    for (size_t i = 1; i + k <= n; i++) {
        if (widx[i] < 0 || widx[i - 1] == widx[i]) continue;  // must start a word
        bool same = true;
        for (size_t j = 0; j < k && same; j++) same = ids[i + j] == w[j] && widx[i + j] == widx[i];
        if (same && (i + k == n || widx[i + k] != widx[i])) {
            *token_index = (int32_t)i;
            break;
        }
    }
    return MULTIACT_OK;
}

}  // namespace multiact

// ================================================================ session

namespace multiact {

multiact_status session_sizes(const multiact_model& m, const multiact_session_params& p, size_t* keep, size_t* scratch, multiact_error* err) {
    const uint64_t B = (uint64_t)p.max_batch, T = (uint64_t)p.max_frames, NT = (uint64_t)p.max_tokens;
    arena_size k;
    k.add_n<int32_t>(B * NT);          // raw ids
    k.add_n<int32_t>(B);               // token counts
    k.add_n<int32_t>(B * NT);          // padded ids
    k.add_n<uint8_t>(B * NT);          // attention mask
    k.add_n<uint8_t>(B * NT);          // key-padding mask
    const size_t text = mdm_text_bytes(m.mdm.hp, p.max_batch, p.max_tokens);
    k.add(text);
    for (int i = 0; i < 3; i++) k.add_n<float>(B * T * MULTIACT_N_FEATURES);  // x, x0, noise
    arena_size sc;
    sc.add_n<float>(B * NT * (uint64_t)m.bert.hp.dim);                   // BERT states H
    const size_t bert = bert_scratch_bytes(m.bert.hp, p.max_tokens, p.max_batch);
    const size_t txt = mdm_text_scratch_bytes(m.mdm.hp, p.max_batch, p.max_tokens);
    sc.add(bert > txt ? bert : txt);
    const size_t step = mdm_scratch_bytes(m.mdm.hp, p.max_batch, p.max_frames, p.max_tokens, p.n_threads);
    if (text == SIZE_MAX || bert == SIZE_MAX || txt == SIZE_MAX || step == SIZE_MAX || k.overflow || sc.overflow)
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "session sizes overflow for batch %d x %d frames x %d tokens",
                    (int)p.max_batch, (int)p.max_frames, (int)p.max_tokens);
    *keep = (size_t)k.bytes + 64;
    *scratch = (size_t)(sc.bytes > step ? sc.bytes : step) + 64;
    return MULTIACT_OK;
}

multiact_status session_guidance_weights(multiact_session* s, multiact_error* err) {
    if (s->tw || !s->guide_w.base) return MULTIACT_OK;
    s->guide_w.reset();
    void* mem = s->guide_w.alloc(sizeof(guide_tweights));
    if (!mem) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "transposed guidance weights");
    guide_tweights* tw = new (mem) guide_tweights();
    const multiact_status st = tweights_build(s->model->mdm, s->params.max_guided_layer, &s->guide_w, tw, err);
    if (st != MULTIACT_OK) return st;
    s->tw = tw;
    release_packed_sources(*s->model);
    return MULTIACT_OK;
}

int32_t session_guide_seqs(const multiact_session_params& p) {
    const int32_t cap = p.max_guided_batch > 0 ? p.max_guided_batch : GUIDE_DEFAULT_SEQS;
    return p.max_batch < cap ? p.max_batch : cap;
}

size_t session_guide_bytes(const multiact_model& m, const multiact_session_params& p) {
    if (p.max_guided_layer < 0) return 0;
    const uint64_t B = (uint64_t)p.max_batch, T = (uint64_t)p.max_frames, NT = (uint64_t)p.max_tokens;
    arena_size g;
    g.add_n<int32_t>(B * MULTIACT_MAX_GUIDED_TOKENS);                           // resolved tokens
    g.add(guide_consts_bytes(m.mdm.hp));                                   // W_v te per layer
    g.add_n<float>(B * T * NT);                                            // exported attention maps
    g.add_n<float>(T * NT);                                                // one sample's map, unpadded
    g.add_n<float>(B * T * MULTIACT_N_FEATURES);                                 // capture pass x0
    const int32_t seqs = session_guide_seqs(p);
    g.add(guide_arena_bytes(m.mdm.hp, p.max_frames, p.max_tokens, p.max_guided_layer, seqs, p.n_threads));
    return g.overflow ? SIZE_MAX : (size_t)g.bytes + 64;
}

}  // namespace multiact

namespace multiact {

void session_free(multiact_session* session) {
    if (!session) return;
    pool_free(session->pool);
    arena_free(&session->keep);
    arena_free(&session->scratch);
    arena_free(&session->guide);
    arena_free(&session->guide_w);
    delete session;
}

multiact_status session_create(const multiact_model* model, const multiact_session_params& params, multiact_session** out,
                               multiact_error* err) {
    if (!model) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_session_create: model is null");
    if (params.n_threads < 1 || params.n_threads > 256)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "n_threads %d outside 1..256", (int)params.n_threads);
    if (params.max_frames < 1 || params.max_frames > MULTIACT_MAX_FRAMES)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "max_frames %d outside 1..%d", (int)params.max_frames, MULTIACT_MAX_FRAMES);
    if (params.max_batch < 1 || params.max_batch > 4096)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "max_batch %d outside 1..4096", (int)params.max_batch);
    if (params.max_tokens < 2 || params.max_tokens > model->bert.hp.max_positions)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "max_tokens %d outside 2..%d", (int)params.max_tokens,
                    (int)model->bert.hp.max_positions);
    if (params.max_guided_layer < -1 || params.max_guided_layer >= model->mdm.hp.n_layers)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "max_guided_layer %d outside -1..%d", (int)params.max_guided_layer,
                    (int)model->mdm.hp.n_layers - 1);
    if (params.max_guided_batch < 0 || params.max_guided_batch > GUIDE_MAX_SEQS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "max_guided_batch %d outside 0..%d (0 = min(max_batch, %d))",
                    (int)params.max_guided_batch, GUIDE_MAX_SEQS, GUIDE_DEFAULT_SEQS);
    size_t keep = 0, scratch = 0;
    multiact_status st = session_sizes(*model, params, &keep, &scratch, err);
    if (st != MULTIACT_OK) return st;
    const size_t guide = session_guide_bytes(*model, params);
    if (guide == SIZE_MAX) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena size overflows");
    std::unique_ptr<multiact_session, void (*)(multiact_session*)> s(new multiact_session(), session_free);
    s->model = model;
    s->params = params;
    if ((st = arena_init(&s->keep, keep, err)) != MULTIACT_OK || (st = arena_init(&s->scratch, scratch, err)) != MULTIACT_OK ||
        (st = arena_init(&s->guide, guide, err)) != MULTIACT_OK)
        return st;
    if (params.max_guided_layer >= 0 && model->weight_type != TYPE_F32) {  // the guidance backward's own precision
        const size_t tb = tweights_bytes(model->mdm, params.max_guided_layer);
        if (tb == SIZE_MAX) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "transposed guidance weights overflow");
        if ((st = arena_init(&s->guide_w, tb + sizeof(guide_tweights) + 64, err)) != MULTIACT_OK) return st;
    }
    if (params.n_threads > 1) {
        s->pool = pool_create(params.n_threads, err);
        if (!s->pool) return err ? err->status : MULTIACT_ERR_OUT_OF_MEMORY;
    }
    *out = s.release();
    return MULTIACT_OK;
}

void session_memory(const multiact_session& session, multiact_memory_report* report) {
    report->weights_bytes = session.model->file.data_size() + session.model->mdm.packed_bytes();
    report->session_bytes = session.keep.cap;
    report->scratch_bytes = session.scratch.cap;
    report->session_peak = session.keep.peak;
    report->scratch_peak = session.scratch.peak;
    report->guide_bytes = session.guide.cap + session.guide_w.cap;  // + the transposed weights
    report->guide_peak = session.guide.peak;
}

}  // namespace multiact


namespace multiact {

multiact_status encode_text(multiact_session* session, const char* prompt, float* hidden, int32_t max_tokens,
                                    int32_t* n_tokens, multiact_error* err) {
    if (!session || !prompt || !hidden || !n_tokens)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_encode_text: null session, prompt, hidden or n_tokens");
    session->keep.reset();
    session->scratch.reset();
    int32_t *ids, *n_ids, N;
    uint8_t *mask, *pad;
    multiact_status st = tokenize_batch(session, &prompt, 1, &ids, &mask, &pad, &n_ids, &N, err);
    if (st != MULTIACT_OK) return st;
    *n_tokens = N;
    if (N > max_tokens)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_encode_text: prompt has %d tokens, hidden holds %d", (int)N,
                    (int)max_tokens);
    return bert_forward(session->model->bert, session->pool, &session->scratch, ids, mask, 1, N, hidden, err,
                        &session->model->file);
}

// ================================================================ generation

multiact_status generate_run(multiact_session* s, const char* const* prompts, const uint64_t* seeds, int32_t n,
                       const multiact_generate_params* params, const generate_hook* hook, float* features, float* joints,
                       multiact_error* err) {
    if (!s || !prompts || !params) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate: null session, prompts or params");
    if (n < 1 || n > s->params.max_batch)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate: batch n = %d outside 1..%d (session max_batch)", (int)n,
                    (int)s->params.max_batch);
    const int32_t T = params->n_frames;
    if (T < 1 || T > s->params.max_frames)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate: n_frames = %d outside 1..%d (session max_frames)", (int)T,
                    (int)s->params.max_frames);
    if (!std::isfinite(params->guidance_scale))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate: guidance_scale is not finite");
    if (!seeds && !params->noise) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate: seeds is null and no noise is given");
    const multiact_model* m = s->model;
    s->keep.reset();
    s->scratch.reset();

    run_ctx c;
    c.s = s;
    c.gp = params;
    c.seeds = seeds;
    c.hook = hook;
    c.per_sample = (int64_t)T * MULTIACT_N_FEATURES;
    int32_t *ids, *n_ids, N;
    uint8_t *mask, *pad;
    multiact_status st = tokenize_batch(s, prompts, n, &ids, &mask, &pad, &n_ids, &N, err);
    if (st != MULTIACT_OK) return st;

    // Text: BERT once per call, then the per-prompt part of every cross-attention.
    float* H = s->scratch.alloc_n<float>((size_t)n * N * m->bert.hp.dim);
    if (!H) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "scratch arena too small for the text states");
    if ((st = bert_forward(m->bert, s->pool, &s->scratch, ids, mask, n, N, H, err, &m->file)) != MULTIACT_OK) return st;
    if ((st = mdm_encode_text(m->mdm, s->pool, &s->keep, &s->scratch, H, pad, n, N, &c.text, err)) != MULTIACT_OK) return st;
    s->scratch.reset();

    const size_t values = (size_t)n * (size_t)c.per_sample;
    float* x = s->keep.alloc_n<float>(values);
    float* x0 = s->keep.alloc_n<float>(values);
    float* noise = s->keep.alloc_n<float>(values);
    if (!x || !x0 || !noise) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "session arena too small for %d x %d frames", (int)n, (int)T);

    c.g.session = s;
    c.g.B = n;
    c.g.T = T;
    c.g.N = N;
    c.g.ids = ids;
    c.g.pad = pad;
    c.g.n_ids = n_ids;
    c.g.text = &c.text;
    c.g.guidance = params->guidance_scale;

    sampler_fns fns;
    fns.denoise = denoise_cb;
    fns.noise = noise_cb;
    fns.pre_step = (hook && hook->pre_step) ? pre_step_cb : nullptr;
    fns.user = &c;
    fns.progress = params->progress;
    fns.progress_user = params->progress_user;
    fns.t_start = hook ? hook->t_start : -1;
    if ((st = sample_ddpm(m->sched, fns, (int64_t)values, x, x0, noise, err)) != MULTIACT_OK) return st;

    // Un-normalize (x * std + mean, float32 as PyTorch does with float32 Mean/Std).
    for (size_t r = 0; r < values / MULTIACT_N_FEATURES; r++) {
        float* row = x + r * MULTIACT_N_FEATURES;
        for (int j = 0; j < MULTIACT_N_FEATURES; j++) row[j] = row[j] * m->std[j] + m->mean[j];
    }
    if (joints) {
        for (int32_t b = 0; b < n; b++) {
            recover_from_ric(x + (size_t)b * c.per_sample, T, joints + (size_t)b * T * MULTIACT_N_JOINTS * 3);
        }
    }
    if (features) std::memcpy(features, x, values * sizeof(float));
    return MULTIACT_OK;
}

}  // namespace multiact
