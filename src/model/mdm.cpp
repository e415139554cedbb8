// mdm.cpp — the MDM trans_dec denoiser; the algebra it exploits is in mdm.h.
#include "model/mdm.h"

#include <cmath>
#include <cstring>
#include <string>

#include "cpu/kernels.h"
#include "cpu/ops.h"
#include "io/tensor_table.h"
#include "model/attention.h"

namespace multiact {

namespace {

// Rows [r0, r1) of W as a weight of its own (rows are contiguous in every storage type).
weight row_slice(const weight& W, int64_t r0, int64_t r1) {
    weight s = W;
    s.rows = r1 - r0;
    s.data = static_cast<const uint8_t*>(W.data) + r0 * row_bytes(W.typ, W.cols);
    return s;
}

// Elementwise helpers split over the pool (values never depend on the split).
// h = LN(tmp + h) row by row: the residual add and the norm in one pass over the rows.
void add_norm(pool* p, float* tmp, float* h, int64_t rows, int64_t D, const float* w, const float* b, float eps) {
    auto job = [&](int64_t r0, int64_t r1, int) {
        add_inplace(tmp + r0 * D, h + r0 * D, (r1 - r0) * D);
        layer_norm(nullptr, tmp + r0 * D, r1 - r0, D, w, b, eps, h + r0 * D);
    };
    pool_for_chunks(p, rows, 16, job);
}
void par_gelu(pool* p, float* x, int64_t n) {
    auto job = [&](int64_t b, int64_t e, int) { gelu(x + b, e - b); };
    pool_for_chunks(p, n, 16 * 1024, job);
}

size_t linear_scratch_max(const mdm_model& m, int64_t M) {
    size_t s = 0;
    const bool bf = m.hp.compute == MULTIACT_COMPUTE_BF16;
    auto see = [&](const weight& W, bool step) {  // step: a step-loop matrix (bf16 dot in compute mode bf16)
        size_t b = linear_scratch_bytes(W, M);
        if (bf && step && linear_bf16_scratch_bytes(M, W.cols) > b) b = linear_bf16_scratch_bytes(M, W.cols);
        if (b > s) s = b;
    };
    see(m.input, false); see(m.output, true); see(m.te0, false); see(m.te2, false); see(m.embed_text, false);
    for (int l = 0; l < m.hp.n_layers; l++) {
        const mdm_layer& L = m.layers[l];
        see(L.sa_qkv, true); see(L.sa_out, true); see(L.ca_q, true); see(L.ca_kv, false); see(L.ca_v, false);
        see(L.ca_out, true); see(L.lin1, true); see(L.lin2, true);
    }
    return s;
}

size_t linear_scratch_bound(const mdm_hparams& hp, int64_t M) {
    // Q8_0 activations: widest input is ff_size or text_dim; the kernel may add its own padding.
    int64_t K = hp.latent_dim;
    if (hp.ff_size > K) K = hp.ff_size;
    if (hp.text_dim > K) K = hp.text_dim;
    weight w;
    w.typ = TYPE_Q8_0;
    w.rows = 1;
    w.cols = (K + QK8_0 - 1) / QK8_0 * QK8_0;
    // bf16 activations (compute mode bf16): the step loop's inputs are latent_dim or ff_size wide.
    const int64_t Kb = hp.ff_size > hp.latent_dim ? hp.ff_size : hp.latent_dim;
    const size_t q = linear_scratch_bytes(w, M), b = hp.compute == MULTIACT_COMPUTE_BF16 ? linear_bf16_scratch_bytes(M, Kb) : 0;
    return q > b ? q : b;
}

// A step-loop matrix: the bf16 dot when the model was loaded for it, else the storage arithmetic.
void step_linear(const mdm_model& m, pool* p, const weight& W, const void* packed, const float* bias, const float* x,
                 int64_t ldx, int64_t M, float* y, int64_t ldy, void* scratch) {
    if (m.hp.compute == MULTIACT_COMPUTE_BF16)
        linear_bf16(p, W, packed, bias, x, ldx, M, y, ldy, scratch);
    else
        linear_packed(p, W, packed, bias, x, ldx, M, y, ldy, scratch);
}

}  // namespace

multiact_status mdm_load(const mact_file& f, const char* prefix, mdm_model* m, multiact_error* err, int32_t compute) {
    *m = mdm_model{};
    mdm_hparams& hp = m->hp;
    if (compute != MULTIACT_COMPUTE_STORAGE && compute != MULTIACT_COMPUTE_BF16)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "compute = %d: expected MULTIACT_COMPUTE_STORAGE (0) or MULTIACT_COMPUTE_BF16 (1)", (int)compute);
    const std::string pre = prefix ? prefix : "";
    const meta_entry meta[] = {
        {"latent_dim", 8, 8192, &hp.latent_dim, nullptr},    {"layers", 1, MDM_MAX_LAYERS, &hp.n_layers, nullptr},
        {"heads", 1, 256, &hp.n_heads, nullptr},              {"ff_size", 1, 65536, &hp.ff_size, nullptr},
        {"n_features", 1, 65536, &hp.n_features, nullptr},    {"text_dim", 1, 65536, &hp.text_dim, nullptr},
        {"diffusion_steps", 1, 1000, &hp.diffusion_steps, nullptr},
    };
    multiact_status st = load_meta(f, pre, meta, err);
    if (st != MULTIACT_OK) return st;
    if (f.find_kv((pre + "ln_eps").c_str()) && (st = f.get_f32((pre + "ln_eps").c_str(), &hp.ln_eps, err)) != MULTIACT_OK)
        return st;
    if (f.find_kv((pre + "guidance_scale").c_str()) &&
        (st = f.get_f32((pre + "guidance_scale").c_str(), &hp.guidance_scale, err)) != MULTIACT_OK)
        return st;
    if (f.find_kv((pre + "noise_schedule").c_str())) {
        std::string sched;
        if ((st = f.get_str((pre + "noise_schedule").c_str(), &sched, err)) != MULTIACT_OK) return st;
        if (sched != "cosine")
            return fail(err, MULTIACT_ERR_MODEL, "metadata '%snoise_schedule' = '%s': only 'cosine' is supported", pre.c_str(),
                        sched.c_str());
    }
    if (hp.n_features != MULTIACT_N_FEATURES)
        return fail(err, MULTIACT_ERR_MODEL, "metadata '%sn_features' = %d, this build needs %d", pre.c_str(),
                    (int)hp.n_features, MULTIACT_N_FEATURES);
    if (hp.latent_dim % hp.n_heads != 0)
        return fail(err, MULTIACT_ERR_MODEL, "latent_dim %d is not a multiple of heads %d", (int)hp.latent_dim, (int)hp.n_heads);

    const int64_t D = hp.latent_dim, F = hp.n_features, FF = hp.ff_size, TD = hp.text_dim;
    const std::string pe_name = pre + "sequence_pos_encoder.pe";
    const mact_tensor* pe = f.find(pe_name.c_str());
    const int64_t P = pe ? pe->shape[0] : 0;  // the table reports a missing table
    const tensor_entry top[] = {
        tensor_weight("input_process.poseEmbedding.weight", D, F, &m->input),
        tensor_f32("input_process.poseEmbedding.bias", {D}, &m->input_b),
        tensor_f32("sequence_pos_encoder.pe", {P, 1, D}, &m->pe),
        tensor_weight("embed_timestep.time_embed.0.weight", D, D, &m->te0),
        tensor_f32("embed_timestep.time_embed.0.bias", {D}, &m->te0_b),
        tensor_weight("embed_timestep.time_embed.2.weight", D, D, &m->te2),
        tensor_f32("embed_timestep.time_embed.2.bias", {D}, &m->te2_b),
        tensor_weight("embed_text.weight", D, TD, &m->embed_text),
        tensor_f32("embed_text.bias", {D}, &m->embed_text_b),
        tensor_weight("output_process.poseFinal.weight", F, D, &m->output),
        tensor_f32("output_process.poseFinal.bias", {F}, &m->output_b),
    };
    if ((st = load_tensors(f, pre, top, err)) != MULTIACT_OK) return st;
    if (P < MULTIACT_MAX_FRAMES || P < hp.diffusion_steps)
        return fail(err, MULTIACT_ERR_MODEL, "tensor '%s' has %lld rows, needs >= %d frames and >= %d steps",
                    pe_name.c_str(), (long long)P, MULTIACT_MAX_FRAMES, (int)hp.diffusion_steps);
    hp.pe_rows = (int32_t)P;

    for (int l = 0; l < hp.n_layers; l++) {
        mdm_layer& L = m->layers[l];
        weight ca_in;
        const float* ca_in_b = nullptr;
        const tensor_entry layer[] = {
            tensor_weight("self_attn.in_proj_weight", 3 * D, D, &L.sa_qkv),
            tensor_f32("self_attn.in_proj_bias", {3 * D}, &L.sa_qkv_b),
            tensor_weight("self_attn.out_proj.weight", D, D, &L.sa_out),
            tensor_f32("self_attn.out_proj.bias", {D}, &L.sa_out_b),
            tensor_weight("multihead_attn.in_proj_weight", 3 * D, D, &ca_in),
            tensor_f32("multihead_attn.in_proj_bias", {3 * D}, &ca_in_b),
            tensor_weight("multihead_attn.out_proj.weight", D, D, &L.ca_out),
            tensor_f32("multihead_attn.out_proj.bias", {D}, &L.ca_out_b),
            tensor_weight("linear1.weight", FF, D, &L.lin1),   tensor_f32("linear1.bias", {FF}, &L.lin1_b),
            tensor_weight("linear2.weight", D, FF, &L.lin2),   tensor_f32("linear2.bias", {D}, &L.lin2_b),
            tensor_f32("norm1.weight", {D}, &L.n1_w),          tensor_f32("norm1.bias", {D}, &L.n1_b),
            tensor_f32("norm2.weight", {D}, &L.n2_w),          tensor_f32("norm2.bias", {D}, &L.n2_b),
            tensor_f32("norm3.weight", {D}, &L.n3_w),          tensor_f32("norm3.bias", {D}, &L.n3_b),
        };
        if ((st = load_tensors(f, pre + "seqTransDecoder.layers." + std::to_string(l) + ".", layer, err)) != MULTIACT_OK)
            return st;
        L.ca_q = row_slice(ca_in, 0, D);
        L.ca_kv = row_slice(ca_in, D, 3 * D);
        L.ca_v = row_slice(ca_in, 2 * D, 3 * D);
        L.ca_q_b = ca_in_b;
        L.ca_kv_b = ca_in_b + D;
        L.ca_v_b = ca_in_b + 2 * D;
    }

    // Pre-packed copies of the step loop's matrices (kernels.h linear_pack, or
    // linear_bf16_pack in compute mode bf16).
    {
        const bool bf = compute == MULTIACT_COMPUTE_BF16;
        struct job { const weight* w; const void** dst; };
        std::vector<job> jobs;
        for (int l = 0; l < hp.n_layers; l++) {
            mdm_layer& L = m->layers[l];
            jobs.push_back({&L.sa_qkv, &L.pk_sa_qkv});
            jobs.push_back({&L.sa_out, &L.pk_sa_out});
            jobs.push_back({&L.ca_q, &L.pk_ca_q});
            jobs.push_back({&L.ca_out, &L.pk_ca_out});
            jobs.push_back({&L.lin1, &L.pk_lin1});
            jobs.push_back({&L.lin2, &L.pk_lin2});
        }
        jobs.push_back({&m->output, &m->pk_output});
        auto bytes = [&](const weight& w) { return bf ? linear_bf16_pack_bytes(w) : linear_pack_bytes(w); };
        for (const job& j : jobs)
            if (bf && !bytes(*j.w))
                return fail(err, MULTIACT_ERR_INVALID_ARG,
                            "compute = MULTIACT_COMPUTE_BF16 needs f32, f16 or bf16 matrices; '%s' weights are %s",
                            pre.c_str(), type_name(j.w->typ));
        size_t total = 0;
        for (const job& j : jobs) total += (bytes(*j.w) + 63) / 64 * 64;
        if (total) {
            m->packed.resize(total + 64);
            uint8_t* at = reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(m->packed.data()) + 63) & ~(uintptr_t)63);
            for (const job& j : jobs) {
                const size_t b = bytes(*j.w);
                if (!b) continue;
                if (bf) linear_bf16_pack(*j.w, at);
                else linear_pack(*j.w, at);
                *j.dst = at;
                at += (b + 63) / 64 * 64;
            }
        }
    }

    hp.compute = compute;

    // Model constants of the unconditional branch: W_v b_text + b_v per layer.
    m->uncond_v.assign((size_t)(hp.n_layers * D), 0.0f);
    std::vector<uint8_t> scratch(linear_scratch_bound(hp, 1) + 64);
    for (int l = 0; l < hp.n_layers; l++)
        linear_scalar(m->layers[l].ca_v, m->layers[l].ca_v_b, m->embed_text_b, D, 1, &m->uncond_v[(size_t)(l * D)], D,
                      scratch.data());

    // The per-step constants of every diffusion step, each product with all steps as its
    // rows: a row's arithmetic does not depend on the others (kernels.h), so each equals
    // what the step computes for itself (mdm_timestep_embedding, mdm_denoise).
    const int64_t S = hp.diffusion_steps, nl = hp.n_layers;
    std::vector<float> te((size_t)(S * D)), h((size_t)(S * D)), u((size_t)(S * D));
    std::vector<uint8_t> ks(linear_scratch_bound(hp, S) + 64);
    linear(nullptr, m->te0, m->te0_b, m->pe, D, S, h.data(), D, ks.data());
    silu(h.data(), S * D);
    linear(nullptr, m->te2, m->te2_b, h.data(), D, S, te.data(), D, ks.data());
    m->step_vte.assign((size_t)(S * nl * D), 0.0f);
    m->step_urow.assign((size_t)(S * nl * D), 0.0f);
    for (int l = 0; l < nl; l++) {
        const mdm_layer& L = m->layers[l];
        float* vte = &m->step_vte[(size_t)(l * D)];
        linear(nullptr, L.ca_v, nullptr, te.data(), D, S, vte, nl * D, ks.data());
        const float* uv = &m->uncond_v[(size_t)(l * D)];
        for (int64_t t = 0; t < S; t++)
            for (int64_t i = 0; i < D; i++) u[(size_t)(t * D + i)] = uv[i] + vte[t * nl * D + i];
        step_linear(*m, nullptr, L.ca_out, L.pk_ca_out, L.ca_out_b, u.data(), D, S, &m->step_urow[(size_t)(l * D)], nl * D,
                    ks.data());
    }
    m->step_rows = (int32_t)S;
    return MULTIACT_OK;
}

// ---------------------------------------------------------------- text

size_t mdm_text_bytes(const mdm_hparams& hp, int32_t max_batch, int32_t max_tokens) {
    arena_size s;
    for (int l = 0; l < hp.n_layers; l++) s.add_n<float>((uint64_t)max_batch * max_tokens * 2 * hp.latent_dim);
    return s.overflow ? SIZE_MAX : (size_t)s.bytes;
}

size_t mdm_text_scratch_bytes(const mdm_hparams& hp, int32_t max_batch, int32_t max_tokens) {
    arena_size s;
    const uint64_t rows = (uint64_t)max_batch * max_tokens;
    s.add_n<float>(rows * hp.latent_dim);
    s.add(linear_scratch_bound(hp, (int64_t)rows) + 64);
    return s.overflow ? SIZE_MAX : (size_t)s.bytes + 64;
}

multiact_status mdm_encode_text(const mdm_model& m, pool* p, arena* keep, arena* scratch, const float* H,
                          const uint8_t* pad, int32_t B, int32_t N, mdm_text* out, multiact_error* err) {
    const mdm_hparams& hp = m.hp;
    const int64_t D = hp.latent_dim, rows = (int64_t)B * N;
    if (B < 1 || N < 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "text batch %d x %d tokens is empty", (int)B, (int)N);
    *out = mdm_text{};
    out->B = B;
    out->N = N;
    out->key_mask = pad;
    const size_t mark = scratch->mark();
    float* E = scratch->alloc_n<float>((size_t)(rows * D));
    void* ks = scratch->alloc(linear_scratch_max(m, rows) + 64);
    if (!E || !ks) {
        scratch->rewind(mark);
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "scratch arena too small for the text of %d prompts x %d tokens", (int)B,
                    (int)N);
    }
    linear(p, m.embed_text, m.embed_text_b, H, hp.text_dim, rows, E, D, ks);
    for (int l = 0; l < hp.n_layers; l++) {
        out->kv[l] = keep->alloc_n<float>((size_t)(rows * 2 * D));
        if (!out->kv[l]) {
            scratch->rewind(mark);
            return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "session arena too small for the cross-attention keys of layer %d", l);
        }
        linear(p, m.layers[l].ca_kv, m.layers[l].ca_kv_b, E, D, rows, out->kv[l], 2 * D, ks);
    }
    scratch->rewind(mark);
    return MULTIACT_OK;
}

// ---------------------------------------------------------------- denoiser

size_t mdm_scratch_bytes(const mdm_hparams& hp, int32_t max_batch, int32_t max_frames, int32_t max_tokens,
                         int32_t n_threads) {
    arena_size s;
    const uint64_t D = hp.latent_dim, R = 2ull * max_batch * max_frames;
    const uint64_t keys = (uint64_t)(max_frames > max_tokens ? max_frames : max_tokens);
    s.add_n<float>(R * D);                     // h
    s.add_n<float>(R * 3 * D);                 // qkv
    s.add_n<float>(R * D);                     // att
    s.add_n<float>(R * D);                     // tmp
    s.add_n<float>(R * hp.ff_size);            // ffn hidden
    s.add_n<float>(R * hp.n_features);         // outputs
    s.add_n<float>(D);                         // te
    s.add_n<float>(D);                         // W_v te
    s.add_n<float>(2 * D);                     // unconditional row
    s.add_n<float>(D);                         // timestep MLP hidden
    s.add(linear_scratch_bound(hp, 1) + 64);   // its kernel scratch
    s.add_n<float>((uint64_t)n_threads * max_frames * keys);  // attention scores per thread
    s.add(linear_scratch_bound(hp, (int64_t)R) + 64);
    return s.overflow ? SIZE_MAX : (size_t)s.bytes + 64;
}

multiact_status mdm_timestep_embedding(const mdm_model& m, pool* p, arena* scratch, int32_t t, float* te, multiact_error* err) {
    const int64_t D = m.hp.latent_dim;
    if (t < 0 || t >= m.hp.pe_rows) return fail(err, MULTIACT_ERR_INVALID_ARG, "timestep %d outside the positional table", (int)t);
    const size_t mark = scratch->mark();
    float* h = scratch->alloc_n<float>((size_t)D);
    void* ks = scratch->alloc(linear_scratch_bound(m.hp, 1) + 64);
    if (!h || !ks) {
        scratch->rewind(mark);
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "scratch arena too small for the timestep embedding");
    }
    linear(p, m.te0, m.te0_b, m.pe + (size_t)t * D, D, 1, h, D, ks);
    silu(h, D);
    linear(p, m.te2, m.te2_b, h, D, 1, te, D, ks);
    scratch->rewind(mark);
    return MULTIACT_OK;
}

multiact_status mdm_denoise(const mdm_model& m, pool* p, arena* scratch, const mdm_step& s, multiact_error* err) {
    const mdm_hparams& hp = m.hp;
    const int64_t D = hp.latent_dim, F = hp.n_features, FF = hp.ff_size, H = hp.n_heads, hd = D / H;
    const int64_t B = s.B, T = s.T;
    if (!s.text || !s.x_t || !s.x0) return fail(err, MULTIACT_ERR_INVALID_ARG, "mdm_denoise: null text, x_t or x0");
    if (B < 1 || s.text->B != B) return fail(err, MULTIACT_ERR_INVALID_ARG, "mdm_denoise: batch %d, text batch %d", (int)B, (int)s.text->B);
    if (T < 1 || T > hp.pe_rows) return fail(err, MULTIACT_ERR_INVALID_ARG, "mdm_denoise: %d frames outside 1..%d", (int)T, (int)hp.pe_rows);
    if (s.t < 0 || s.t >= hp.pe_rows) return fail(err, MULTIACT_ERR_INVALID_ARG, "mdm_denoise: timestep %d", (int)s.t);
    if (s.attn && (s.attn_layer < 0 || s.attn_layer >= hp.n_layers || s.branches == MDM_UNCOND_ONLY))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "mdm_denoise: attention layer %d not available", (int)s.attn_layer);
    const bool has_c = s.branches != MDM_UNCOND_ONLY, has_u = s.branches != MDM_COND_ONLY;
    const int64_t nb = (has_c ? 1 : 0) + (has_u ? 1 : 0);
    const int64_t BT = B * T, R = nb * BT;
    const int64_t c0 = 0, u0 = has_c ? BT : 0;  // first row of each branch
    const int64_t N = s.text->N;
    const int64_t keys = T > N ? T : N;
    const int nth = pool_threads(p);

    const size_t mark = scratch->mark();
    float* h = scratch->alloc_n<float>((size_t)(R * D));
    float* qkv = scratch->alloc_n<float>((size_t)(R * 3 * D));
    float* att = scratch->alloc_n<float>((size_t)(R * D));
    float* tmp = scratch->alloc_n<float>((size_t)(R * D));
    float* ff = scratch->alloc_n<float>((size_t)(R * FF));
    float* out = s.raw ? s.raw : scratch->alloc_n<float>((size_t)(R * F));
    float* te = scratch->alloc_n<float>((size_t)D);
    float* vte = scratch->alloc_n<float>((size_t)D);
    float* urow = scratch->alloc_n<float>((size_t)(2 * D));
    float* scores = scratch->alloc_n<float>((size_t)(nth * T * keys));
    void* ks = scratch->alloc(linear_scratch_max(m, R) + 64);
    if (!h || !qkv || !att || !tmp || !ff || !out || !te || !vte || !urow || !scores || !ks) {
        scratch->rewind(mark);
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "scratch arena too small for a denoiser pass of %d x %d frames",
                    (int)B, (int)T);
    }

    const bool table = m.vte_row(s.t, 0) != nullptr;  // the step's constants were made at load
    if (!table) {
        multiact_status st = mdm_timestep_embedding(m, p, scratch, s.t, te, err);
        if (st != MULTIACT_OK) { scratch->rewind(mark); return st; }
    }

    // Input projection + positional encoding, once; both branches start equal.
    linear(p, m.input, m.input_b, s.x_t, F, BT, h, D, ks);
    for (int64_t b = 0; b < B; b++) add_inplace(h + b * T * D, m.pe, T * D);

    const float scale = 1.0f / std::sqrt((float)hd);
    for (int l = 0; l < hp.n_layers; l++) {
        const mdm_layer& L = m.layers[l];
        // Self-attention. In layer 0 both branches have the same input: compute it once.
        const int64_t Rs = (l == 0) ? BT : R, nseq = (l == 0) ? B : nb * B;
        step_linear(m, p, L.sa_qkv, L.pk_sa_qkv, L.sa_qkv_b, h, D, Rs, qkv, 3 * D, ks);
        attention_args sa;
        sa.n_seq = nseq; sa.heads = H; sa.head_dim = hd; sa.Tq = T; sa.Tk = T;
        sa.q = qkv; sa.ldq = 3 * D; sa.q_seq = T * 3 * D;
        sa.k = qkv + D; sa.ldk = 3 * D; sa.k_seq = T * 3 * D;
        sa.v = qkv + 2 * D; sa.ldv = 3 * D; sa.v_seq = T * 3 * D;
        sa.o = att; sa.ldo = D; sa.o_seq = T * D;
        sa.scores = scores; sa.n_slots = nth; sa.slot_floats = T * keys; sa.scale = scale;
        attention(p, sa);
        step_linear(m, p, L.sa_out, L.pk_sa_out, L.sa_out_b, att, D, Rs, tmp, D, ks);
        add_norm(p, tmp, h, Rs, D, L.n1_w, L.n1_b, hp.ln_eps);
        if (l == 0 && nb == 2) std::memcpy(h + BT * D, h, (size_t)(BT * D) * sizeof(float));

        // Cross-attention. Per step only W_v te is needed (see mdm.h).
        const float* wv = table ? m.vte_row(s.t, l) : vte;
        if (!table) linear(p, L.ca_v, nullptr, te, D, 1, vte, D, ks);
        if (has_c) {
            step_linear(m, p, L.ca_q, L.pk_ca_q, L.ca_q_b, h + c0 * D, D, BT, qkv, D, ks);
            attention_args ca;
            ca.n_seq = B; ca.heads = H; ca.head_dim = hd; ca.Tq = T; ca.Tk = N;
            ca.q = qkv; ca.ldq = D; ca.q_seq = T * D;
            ca.k = s.text->kv[l]; ca.ldk = 2 * D; ca.k_seq = N * 2 * D;
            ca.v = s.text->kv[l] + D; ca.ldv = 2 * D; ca.v_seq = N * 2 * D;
            ca.o = att; ca.ldo = D; ca.o_seq = T * D;
            ca.mask = s.text->key_mask; ca.mask_seq = N;
            ca.scores = scores; ca.n_slots = nth; ca.slot_floats = T * keys; ca.scale = scale;
            ca.avg = s.attn && l == s.attn_layer ? s.attn : nullptr;
            attention(p, ca);
            add_row_broadcast(att, BT, D, wv);  // P (V_txt + W_v te) = P V_txt + W_v te
            step_linear(m, p, L.ca_out, L.pk_ca_out, L.ca_out_b, att, D, BT, tmp + c0 * D, D, ks);
        }
        if (has_u) {
            // out_proj(W_v b_text + b_v + W_v te), the same row for every frame.
            const float* row = table ? m.urow_row(s.t, l) : urow + D;
            if (!table) {
                const float* uv = &m.uncond_v[(size_t)(l * D)];
                for (int64_t i = 0; i < D; i++) urow[i] = uv[i] + vte[i];
                step_linear(m, p, L.ca_out, L.pk_ca_out, L.ca_out_b, urow, D, 1, urow + D, D, ks);
            }
            for (int64_t r = 0; r < BT; r++) std::memcpy(tmp + (u0 + r) * D, row, (size_t)D * sizeof(float));
        }
        add_norm(p, tmp, h, R, D, L.n2_w, L.n2_b, hp.ln_eps);

        // Feed-forward.
        step_linear(m, p, L.lin1, L.pk_lin1, L.lin1_b, h, D, R, ff, FF, ks);
        par_gelu(p, ff, R * FF);
        step_linear(m, p, L.lin2, L.pk_lin2, L.lin2_b, ff, FF, R, tmp, D, ks);
        add_norm(p, tmp, h, R, D, L.n3_w, L.n3_b, hp.ln_eps);
    }

    step_linear(m, p, m.output, m.pk_output, m.output_b, h, D, R, out, F, ks);
    const int64_t n = BT * F;
    if (nb == 2) {
        const float* c = out;
        const float* u = out + n;
        const float g = s.guidance;
        for (int64_t i = 0; i < n; i++) s.x0[i] = u[i] + g * (c[i] - u[i]);
    } else {
        std::memcpy(s.x0, out, (size_t)n * sizeof(float));
    }
    scratch->rewind(mark);
    return MULTIACT_OK;
}

}  // namespace multiact
