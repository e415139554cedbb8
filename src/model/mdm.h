// mdm.h — the MDM trans_dec denoiser (docs/backbone.md §3): input Linear F→D plus the
// sinusoidal table, n post-norm TransformerDecoderLayers (self-attention over
// frames, cross-attention to memory = embed_text(BERT states) + timestep MLP,
// exact-GELU FFN), no final norm, output Linear D→F.
//
// Internal layout: activations are rows [branch][sample][frame][D], branch 0 =
// conditional, 1 = unconditional (classifier-free guidance runs both as one
// batch through every shared linear layer).
//
// Work done once per prompt (mdm_encode_text): E = embed_text(H) and, for every
// layer, the text part of the cross-attention keys/values
//   K_txt = W_k E + b_k,  V_txt = W_v E + b_v.
// The per-step memory is E + te (te = timestep embedding, one vector), so
//   K = K_txt + W_k te: a shift equal for every key, which softmax ignores
//       (q·(k + c) = q·k + q·c, and q·c is constant over the keys of a query);
//   V = V_txt + W_v te: probabilities sum to 1, so P V = P V_txt + W_v te.
// Per step each layer therefore only needs the vector W_v te.
// Unconditional branch: the text states are zeros, every memory row equals
// m = embed_text.bias + te, and attention over identical rows returns their
// value, so its cross-attention output is out_proj(W_v m + b_v) for every
// frame: W_o (W_v b_text + b_v + W_v te) + b_o, one vector per layer and step.
#pragma once

#include <vector>

#include "core/arena.h"
#include "core/common.h"
#include "io/mact.h"
#include "core/pool.h"

namespace multiact {

constexpr int MDM_MAX_LAYERS = 32;

struct mdm_hparams {
    int32_t latent_dim = 512, n_layers = 8, n_heads = 4, ff_size = 1024;
    int32_t n_features = 263, text_dim = 768, diffusion_steps = 50;
    int32_t pe_rows = 0;           // rows of the positional table
    float   ln_eps = 1e-5f;
    float   guidance_scale = 2.5f; // container default for CFG
    int32_t compute = 0;           // MULTIACT_COMPUTE_*: the step loop's matrices in bf16 dots when 1 (mdm_load)
};

struct mdm_layer {
    weight sa_qkv, sa_out;          // self_attn in_proj [3D, D], out_proj [D, D]
    weight ca_q, ca_kv, ca_v, ca_out;  // multihead_attn in_proj rows [0,D), [D,3D), [2D,3D); out_proj
    weight lin1, lin2;
    const float *sa_qkv_b = nullptr, *sa_out_b = nullptr;
    const float *ca_q_b = nullptr, *ca_kv_b = nullptr, *ca_v_b = nullptr, *ca_out_b = nullptr;
    const float *lin1_b = nullptr, *lin2_b = nullptr;
    const float *n1_w = nullptr, *n1_b = nullptr, *n2_w = nullptr, *n2_b = nullptr, *n3_w = nullptr, *n3_b = nullptr;
    // The same matrices pre-packed at load: for the active backend (linear_pack; null: none),
    // or with hp.compute = bf16 as bf16 panels (linear_bf16_pack).
    const void *pk_sa_qkv = nullptr, *pk_sa_out = nullptr, *pk_ca_q = nullptr, *pk_ca_out = nullptr;
    const void *pk_lin1 = nullptr, *pk_lin2 = nullptr;
};

struct mdm_model {
    mdm_hparams hp;
    weight input;        const float* input_b = nullptr;       // poseEmbedding [D, F]
    const float* pe = nullptr;                                 // [pe_rows][D] (sequence_pos_encoder.pe)
    weight te0, te2;     const float *te0_b = nullptr, *te2_b = nullptr;  // embed_timestep.time_embed.{0,2}
    weight embed_text;   const float* embed_text_b = nullptr;  // [D, text_dim]
    weight output;       const float* output_b = nullptr;      // poseFinal [F, D]
    mdm_layer layers[MDM_MAX_LAYERS];
    // Model constants of the unconditional cross-attention: W_v b_text + b_v per layer, [n_layers][D].
    std::vector<float> uncond_v;
    // Per-step constants for t < step_rows (= diffusion_steps), made once at load with the
    // step's own kernels, so they are bit-identical to computing them in the step:
    // W_v te(t) per layer, and the unconditional branch's cross-attention row
    // out_proj(W_v b_text + b_v + W_v te(t)). [step_rows][n_layers][D] each.
    std::vector<float> step_vte, step_urow;
    int32_t step_rows = 0;
    const float* vte_row(int32_t t, int32_t l) const {
        return t >= 0 && t < step_rows ? &step_vte[((size_t)t * hp.n_layers + l) * hp.latent_dim] : nullptr;
    }
    const float* urow_row(int32_t t, int32_t l) const {
        return t >= 0 && t < step_rows ? &step_urow[((size_t)t * hp.n_layers + l) * hp.latent_dim] : nullptr;
    }
    const void* pk_output = nullptr;
    // Storage of the pre-packed weights (a copy of the matrices; counted as model memory).
    std::vector<uint8_t> packed;
    size_t packed_bytes() const { return packed.size(); }
    // The pk_ pointers point into `packed`: moving keeps them valid, a copy would not.
    mdm_model() = default;
    mdm_model(mdm_model&&) = default;
    mdm_model& operator=(mdm_model&&) = default;
    mdm_model(const mdm_model&) = delete;
    mdm_model& operator=(const mdm_model&) = delete;
};

// Reads "<prefix>..." tensors (MDM state-dict names) and "<prefix>latent_dim"-style
// metadata ("mdm.layers", "mdm.heads", ...) from f. The file must outlive m.
// compute = MULTIACT_COMPUTE_BF16 packs the step loop's matrices as bf16 (not for Q8_0).
multiact_status mdm_load(const mact_file& f, const char* prefix, mdm_model* m, multiact_error* err,
                         int32_t compute = 0);

// The per-prompt part of the cross-attention.
struct mdm_text {
    int32_t B = 0, N = 0;               // samples, padded token count
    const uint8_t* key_mask = nullptr;  // [B][N], non-zero = padding token (excluded as a key)
    float* kv[MDM_MAX_LAYERS] = {};     // per layer [B*N][2D]: K_txt in columns [0,D), V_txt in [D,2D)
};

// Bytes mdm_encode_text takes from `keep` and (temporarily) from `scratch`.
size_t mdm_text_bytes(const mdm_hparams& hp, int32_t max_batch, int32_t max_tokens);
size_t mdm_text_scratch_bytes(const mdm_hparams& hp, int32_t max_batch, int32_t max_tokens);

// H [B][N][text_dim] (BERT last_hidden_state), pad [B][N] (non-zero = padding).
// Fills *out with pointers into `keep` (which must live as long as *out is used);
// the mask pointer is copied, not the mask: it must outlive *out too.
multiact_status mdm_encode_text(const mdm_model& m, pool* p, arena* keep, arena* scratch, const float* H,
                          const uint8_t* pad, int32_t B, int32_t N, mdm_text* out, multiact_error* err);

enum mdm_branches : int32_t {
    MDM_CFG = 0,        // conditional + unconditional, x0 = u + s (c - u)
    MDM_COND_ONLY = 1,  // conditional only, x0 = c
    MDM_UNCOND_ONLY = 2 // unconditional only, x0 = u
};

struct mdm_step {
    int32_t        B = 0, T = 0;   // samples (== text->B), frames
    int32_t        t = 0;          // diffusion timestep, indexes pe[t]
    mdm_branches   branches = MDM_CFG;
    float          guidance = 2.5f;
    const float*   x_t = nullptr;  // [B][T][F]
    float*         x0 = nullptr;   // [B][T][F]
    const mdm_text* text = nullptr;
    // Optional: raw outputs of the branches run, [n_branches][B][T][F] (cond first).
    float*         raw = nullptr;
    // Optional: head-averaged conditional cross-attention probabilities of layer
    // attn_layer, [B][T][N] (needs a branch set with the conditional pass).
    float*         attn = nullptr;
    int32_t        attn_layer = 0;
};

// Scratch one mdm_denoise needs (rewound before returning).
size_t mdm_scratch_bytes(const mdm_hparams& hp, int32_t max_batch, int32_t max_frames, int32_t max_tokens,
                         int32_t n_threads);

multiact_status mdm_denoise(const mdm_model& m, pool* p, arena* scratch, const mdm_step& s, multiact_error* err);

// Timestep embedding te = time_embed.2(SiLU(time_embed.0(pe[t]))) into te[D]; scratch for the kernels.
multiact_status mdm_timestep_embedding(const mdm_model& m, pool* p, arena* scratch, int32_t t, float* te, multiact_error* err);

}  // namespace multiact
