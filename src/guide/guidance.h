// guidance.h — MultiAct attention guidance (paper §3.2, Alg. 1–2;
// docs/method.md §2) and the Attend-and-Excite* baseline (docs/method.md §7.3), as
// edits of x_t before a diffusion step's model evaluation.
//
// MultiAct: for layer ℓ and token m, A_ℓ ∈ R^{N×M} is the head-averaged
// cross-attention of the conditional pass, and
//     L_atn = (1/N) Σ_i (1 − A_ℓ[i, m])²,   x_t ← x_t − η ∇_{x_t} L_atn   (r times).
// The normalised rule (beyond the paper; docs/method.md, "Normalised step")
// instead moves x_t by the fraction η of its own norm per iteration:
//     x_t ← x_t − η ‖x_t‖ ∇L / ‖∇L‖   (Frobenius norms over the sample's [T][F]).
// The gradient runs through the input projection, positional encoding and
// layers 0…ℓ up to layer ℓ's cross-attention softmax; later layers are not run.
#pragma once

#include "core/arena.h"
#include "core/common.h"
#include "guide/grad.h"
#include "guide/tweights.h"
#include "model/mdm.h"
#include "core/pool.h"

namespace multiact {

constexpr int GUIDE_MAX_TOKENS = 8;
// Samples one guidance tape carries at most (guide_multiact_batch): four, the
// test-time scaling candidates of the paper; a session reserves a tape for
// min(max_batch, max_guided_batch or GUIDE_DEFAULT_SEQS) samples, larger batches run in chunks.
constexpr int GUIDE_MAX_SEQS = 4;
// Samples per tape when the session leaves max_guided_batch at 0: two keeps test-time
// scaling's four candidates of the full-size q8_0 model under 150 MiB (docs/memory.md).
constexpr int GUIDE_DEFAULT_SEQS = 2;

// The update of one guidance iteration (values of multiact_step_rule).
constexpr int32_t GUIDE_STEP_RAW = 0;         // x ← x − η ∇L (the paper)
constexpr int32_t GUIDE_STEP_NORMALIZED = 1;  // x ← x − η ‖x‖ ∇L / ‖∇L‖

struct guide_params {
    int32_t layer = 5;                   // ℓ
    int32_t n_tokens = 1;                // 1 = the paper; more = sum of the tokens' losses
    int32_t tokens[GUIDE_MAX_TOKENS] = {1};  // WordPiece indices ([CLS] = 0)
    float   eta = 0.02f;                 // η
    int32_t iters = 18;                  // r
    int32_t step_rule = GUIDE_STEP_RAW;  // GUIDE_STEP_RAW or GUIDE_STEP_NORMALIZED
};

// Attend-and-Excite* (docs/method.md §7.3): all layers averaged, [CLS] dropped,
// ×100 re-softmax, 1-D Gaussian smoothing (k = 3, σ = 0.5, reflect), score =
// max over frames, loss = max over tokens of max(0, 1 − score).
struct aande_params {
    int32_t n_tokens = 1;
    int32_t tokens[GUIDE_MAX_TOKENS] = {1};
    float   scale_factor = 20.0f;        // step size = scale_factor · sqrt(linspace(1, 0.5, steps)[k])
    int32_t max_step = 25;               // guided loop steps k = 0 … max_step-1
    int32_t max_refine = 20;             // iterations at the refinement steps
    bool    drop_sep = false;            // also drop [SEP] before the re-softmax
};

// Arena bytes one guidance iteration needs for frames T, tokens N and layers
// 0…last (the tape's values and gradients, the loss buffers, kernel scratch).
// max_seqs: samples one tape carries (guide_multiact_batch); n_threads: the
// pool's threads (each takes attention backward jobs with its own buffers).
size_t guide_arena_bytes(const mdm_hparams& hp, int32_t max_frames, int32_t max_tokens, int32_t last_layer,
                         int32_t max_seqs = 1, int32_t n_threads = 1);

// Per-step constants of the conditional pass at timestep t: the timestep
// embedding te and, per layer, W_v te (the memory's value shift; mdm.h).
// tw (optional): transposed weight copies for a backward in the file's own
// storage type (guide/tweights.h); null or f32 weights: the f32 backward.
struct guide_step_consts {
    float* wv_te = nullptr;  // [n_layers][D]
    const guide_tweights* tw = nullptr;
};
size_t guide_consts_bytes(const mdm_hparams& hp);
multiact_status guide_prepare_step(const mdm_model& m, pool* p, arena* scratch, int32_t t, guide_step_consts* c,
                             multiact_error* err);

// MultiAct guidance of sample b of `text` at timestep t: r iterations of
// x ← x − η ∇L (or the normalised rule of gp.step_rule) on x [T][F]
// (normalized features), in place. `work` is rewound between iterations.
// losses (optional, [iters]) receives L before each update.
multiact_status guide_multiact(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b,
                         const guide_step_consts& c, float* x, int32_t T, const guide_params& gp, float* losses,
                         multiact_error* err);

// The same for samples b0 … b0+n-1 on one tape: their frames are stacked as
// the rows of every matrix product (weights read once per iteration, n times
// the rows), each attends to its own frames and text. gp[i] belongs to sample
// b0+i: one layer and iteration count for all, tokens, η and rule its own.
// x [n][T][F] in place; losses (optional) [n][iters]. Each sample's result is
// the one guide_multiact gives it alone (test_guidance.cpp).
multiact_status guide_multiact_batch(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b0, int32_t n,
                                     const guide_step_consts& c, float* x, int32_t T, const guide_params* gp, float* losses,
                                     multiact_error* err);

// The MultiAct loss and ∇_x of it at x, without updating (for parity tests).
multiact_status guide_multiact_grad(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b,
                              const guide_step_consts& c, const float* x, int32_t T, const guide_params& gp,
                              float* loss, float* grad, multiact_error* err);
// Losses [n] and gradients [n][T][F] of samples b0 … b0+n-1 on one tape.
multiact_status guide_multiact_grad_batch(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b0, int32_t n,
                                          const guide_step_consts& c, const float* x, int32_t T, const guide_params* gp,
                                          float* loss, float* grad, multiact_error* err);

// One A&E* update at loop step k: iterates (refinement steps 0/10/20 until the
// worst token reaches 0.05/0.5/0.8, at most max_refine times; else once).
// *score_out (optional) gets the worst token's final score.
multiact_status guide_aande(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b,
                      const guide_step_consts& c, float* x, int32_t T, int32_t k, int32_t n_steps,
                      const aande_params& ap, float* score_out, multiact_error* err);

}  // namespace multiact
