// timeline_generate.cpp — one STMC sample of a planned timeline (docs/timeline.md
// §3; nv-tlabs/stmc integration/stmc_mdm/stmc_wrapper.py p_mean_variance): the
// whole-timeline x_t runs through the usual DDPM loop (model/sampler.h); at
// every step its crops go through the denoiser as one CFG batch and their x̂0
// are stitched into one whole-timeline x̂0. Every buffer comes from two arenas
// sized from the plan before the first step.
#include <algorithm>
#include <cstring>
#include <vector>

#include "core/arena.h"
#include "core/rng.h"
#include "model/model.h"
#include "model/motion.h"
#include "model/sampler.h"
#include "timeline/timeline.h"

namespace multiact {

namespace {

struct tl_arenas {
    arena keep, scratch;
    ~tl_arenas() {
        arena_free(&keep);
        arena_free(&scratch);
    }
};

struct tl_ctx {
    multiact_session* s = nullptr;
    const tl_plan* plan = nullptr;
    const tl_run_params* rp = nullptr;
    arena* scratch = nullptr;
    uint64_t seed = 0;
    int64_t values = 0;  // buffer_frames * 263
    mdm_text text;                // every crop, in batch order
    std::vector<int32_t> order;   // crop in each batch slot
    float *xb = nullptr, *x0b = nullptr, *raw = nullptr;
};

multiact_status tl_noise_cb(void* user, int32_t draw, float* out, multiact_error*) {
    tl_ctx& c = *static_cast<tl_ctx*>(user);
    if (c.rp->noise)
        std::memcpy(out, c.rp->noise + (size_t)draw * (size_t)c.values, (size_t)c.values * sizeof(float));
    else
        rng_normal_par(c.s->pool, c.seed, (uint32_t)draw, c.values, out);
    return MULTIACT_OK;
}

multiact_status tl_denoise_cb(void* user, int32_t t, const float* x_t, float* x0, multiact_error* err) {
    tl_ctx& c = *static_cast<tl_ctx*>(user);
    const tl_plan& plan = *c.plan;
    const mdm_model& mdm = c.s->model->mdm;
    const size_t F = MULTIACT_N_FEATURES, N = (size_t)c.text.N, D2 = 2 * (size_t)mdm.hp.latent_dim;
    c.scratch->reset();
    tl_gather(plan, x_t, c.xb);
    for (const tl_group& g : plan.groups) {  // one CFG batch per window length (one group by default)
        mdm_text v;  // the group's rows of the text cache
        v.B = g.count;
        v.N = c.text.N;
        v.key_mask = c.text.key_mask + (size_t)g.first * N;
        for (int32_t l = 0; l < mdm.hp.n_layers; l++) v.kv[l] = c.text.kv[l] + (size_t)g.first * N * D2;
        const int64_t row0 = plan.off[c.order[g.first]];
        mdm_step st;
        st.B = g.count;
        st.T = g.len;
        st.t = t;
        st.branches = MDM_CFG;
        st.guidance = c.rp->guidance;
        st.x_t = c.xb + (size_t)row0 * F;
        st.x0 = c.x0b + (size_t)row0 * F;
        st.text = &v;
        st.raw = c.raw;
        const multiact_status s = mdm_denoise(mdm, c.s->pool, c.scratch, st, err);
        if (s != MULTIACT_OK) return s;
        // A transition crop contributes its unconditional prediction (DiffCollage).
        const size_t row = (size_t)g.len * F;
        const float* u = c.raw + (size_t)g.count * row;
        for (int32_t i = 0; i < g.count; i++) {
            const int32_t k = c.order[g.first + i];
            if (plan.crops[k].text < 0) std::memcpy(c.x0b + (size_t)plan.off[k] * F, u + (size_t)i * row, row * sizeof(float));
        }
    }
    tl_stitch(plan, c.x0b, x0);
    return MULTIACT_OK;
}

}  // namespace

multiact_status tl_generate(multiact_session* s, const tl_plan& plan, uint64_t seed, const tl_run_params& rp, float* features,
                            float* joints, multiact_error* err) {
    const multiact_model* m = s->model;
    const mdm_hparams& hp = m->mdm.hp;
    const int32_t B = (int32_t)plan.crops.size(), nt = (int32_t)plan.texts.size(), W = plan.window;
    if (W < 1 || W > hp.pe_rows || W > MULTIACT_MAX_FRAMES)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: window of %d frames outside 1..%d", (int)W,
                    (int)(hp.pe_rows < MULTIACT_MAX_FRAMES ? hp.pe_rows : MULTIACT_MAX_FRAMES));
    if (nt < 1 || B < nt) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: the plan has no text crop");
    for (int32_t k = 0; k < nt; k++)
        if (plan.crops[k].text != k) return fail(err, MULTIACT_ERR_INTERNAL, "timeline: crop %d is not text %d", (int)k, (int)k);

    // Tokens of every text crop, padded to the longest.
    const int32_t maxt = s->params.max_tokens;
    std::vector<int32_t> raw_ids((size_t)nt * maxt), n_ids((size_t)nt);
    int32_t N = 2;
    for (int32_t k = 0; k < nt; k++) {
        multiact_status st = m->tok.encode(plan.texts[k].c_str(), raw_ids.data() + (size_t)k * maxt, nullptr, maxt, &n_ids[k], err);
        if (st != MULTIACT_OK) return st;
        if (n_ids[k] > N) N = n_ids[k];
    }

    const uint64_t F = MULTIACT_N_FEATURES, L = (uint64_t)plan.buffer_frames, TD = (uint64_t)m->bert.hp.dim;
    arena_size ks;
    ks.add_n<int32_t>((uint64_t)nt * N);  // ids
    ks.add_n<uint8_t>((uint64_t)nt * N);  // attention mask
    ks.add_n<uint8_t>((uint64_t)B * N);   // key padding of every crop
    ks.add_n<float>((uint64_t)B * N * TD);  // text states in batch order (zero for transitions)
    ks.add_n<float>((uint64_t)nt * N * TD); // BERT's output
    const size_t text_bytes = mdm_text_bytes(hp, B, N);
    ks.add(text_bytes);
    for (int i = 0; i < 3; i++) ks.add_n<float>(L * F);  // x, x̂0, noise
    uint64_t raw_rows = 0;
    int32_t gmax_b = 1, gmax_t = 1;
    for (const tl_group& g : plan.groups) {
        raw_rows = std::max(raw_rows, (uint64_t)g.count * (uint64_t)g.len);
        gmax_b = std::max(gmax_b, g.count);
        gmax_t = std::max(gmax_t, g.len);
    }
    const uint64_t rows = (uint64_t)plan.batch_rows;
    ks.add_n<float>(rows * F);                           // crops in
    ks.add_n<float>(rows * F);                           // crops' x̂0
    ks.add_n<float>(2ull * raw_rows * F);                // both branches of one call
    const size_t bs = bert_scratch_bytes(m->bert.hp, N, nt), ts = mdm_text_scratch_bytes(hp, B, N);
    const size_t ds = mdm_scratch_bytes(hp, gmax_b, gmax_t, N, s->params.n_threads);
    if (text_bytes == SIZE_MAX || bs == SIZE_MAX || ts == SIZE_MAX || ds == SIZE_MAX || ks.overflow)
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "timeline: arena sizes overflow for %d crops x %d frames", (int)B, (int)W);
    size_t sc = bs > ts ? bs : ts;
    if (ds > sc) sc = ds;
    tl_arenas a;
    multiact_status st = arena_init(&a.keep, (size_t)ks.bytes + 64, err);
    if (st != MULTIACT_OK) return st;
    if ((st = arena_init(&a.scratch, sc + 64, err)) != MULTIACT_OK) return st;

    int32_t* ids = a.keep.alloc_n<int32_t>((size_t)nt * N);
    uint8_t* mask = a.keep.alloc_n<uint8_t>((size_t)nt * N);
    uint8_t* pad = a.keep.alloc_n<uint8_t>((size_t)B * N);
    float* H = a.keep.alloc_n<float>((size_t)B * N * TD);
    float* Ht = a.keep.alloc_n<float>((size_t)nt * N * TD);
    if (!ids || !mask || !pad || !H || !Ht) return fail(err, MULTIACT_ERR_INTERNAL, "timeline: arena sizing is wrong");
    for (int32_t b = 0; b < B; b++) {
        const size_t r = (size_t)plan.slot[b];
        for (int32_t i = 0; i < N; i++) {
            // Transition crops: [CLS] [SEP] of zero states; only their unconditional branch is used.
            const bool real = b < nt ? i < n_ids[b] : i < 2;
            if (b < nt) {
                ids[(size_t)b * N + i] = real ? raw_ids[(size_t)b * maxt + i] : m->tok.id_pad();
                mask[(size_t)b * N + i] = real ? 1 : 0;
            }
            pad[r * N + i] = real ? 0 : 1;
        }
    }
    if ((st = bert_forward(m->bert, s->pool, &a.scratch, ids, mask, nt, N, Ht, err, &m->file)) != MULTIACT_OK) return st;
    for (int32_t b = 0; b < B; b++) {
        float* dst = H + (size_t)plan.slot[b] * N * TD;
        if (b < nt)
            std::memcpy(dst, Ht + (size_t)b * N * TD, (size_t)N * TD * sizeof(float));
        else
            std::memset(dst, 0, (size_t)N * TD * sizeof(float));
    }
    a.scratch.reset();
    tl_ctx c;
    if ((st = mdm_encode_text(m->mdm, s->pool, &a.keep, &a.scratch, H, pad, B, N, &c.text, err)) != MULTIACT_OK) return st;
    a.scratch.reset();

    c.s = s;
    c.plan = &plan;
    c.rp = &rp;
    c.scratch = &a.scratch;
    c.seed = seed;
    c.values = (int64_t)(L * F);
    float* x = a.keep.alloc_n<float>((size_t)(L * F));
    float* x0 = a.keep.alloc_n<float>((size_t)(L * F));
    float* noise = a.keep.alloc_n<float>((size_t)(L * F));
    c.xb = a.keep.alloc_n<float>((size_t)(rows * F));
    c.x0b = a.keep.alloc_n<float>((size_t)(rows * F));
    c.raw = a.keep.alloc_n<float>((size_t)(2 * raw_rows * F));
    c.order.assign((size_t)B, 0);
    for (int32_t k = 0; k < B; k++) c.order[(size_t)plan.slot[k]] = k;
    if (!x || !x0 || !noise || !c.xb || !c.x0b || !c.raw) return fail(err, MULTIACT_ERR_INTERNAL, "timeline: arena sizing is wrong");

    sampler_fns fns;
    fns.denoise = tl_denoise_cb;
    fns.noise = tl_noise_cb;
    fns.user = &c;
    fns.progress = rp.progress;
    fns.progress_user = rp.progress_user;
    if ((st = sample_ddpm(m->sched, fns, c.values, x, x0, noise, err)) != MULTIACT_OK) return st;

    const int32_t T = plan.n_frames;
    for (int32_t r = 0; r < T; r++) {
        float* row = x + (size_t)r * F;
        for (int j = 0; j < MULTIACT_N_FEATURES; j++) row[j] = row[j] * m->std[j] + m->mean[j];
    }
    if (joints) recover_from_ric(x, T, joints);
    if (features) std::memcpy(features, x, (size_t)T * F * sizeof(float));
    return MULTIACT_OK;
}

}  // namespace multiact
