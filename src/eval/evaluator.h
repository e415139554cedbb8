// evaluator.h — the T2M text–motion evaluator (docs/evaluator.md §2–5):
// MovementConvEncoder, MotionEncoderBiGRUCo, TextEncoderBiGRUCo loaded from a
// "t2m_evaluator" container (weights_converter/README.md), the motion input
// of MDM's pipeline and the caption input of eval_text.h.
#pragma once

#include <memory>

#include "core/arena.h"
#include "eval/eval_text.h"
#include "io/mact.h"

namespace multiact {

struct gru_weights {
    weight      w_ih[2], w_hh[2];      // [3H, in] / [3H, H]; [0] forward, [1] backward (_reverse)
    const float* b_ih[2] = {nullptr, nullptr};
    const float* b_hh[2] = {nullptr, nullptr};
    const float* h0 = nullptr;         // learned initial states [2][H]
    int64_t      in = 0, H = 0;
};

struct head_weights {  // output_net: Linear -> LayerNorm -> LeakyReLU -> Linear
    weight       w0, w3;
    const float* b0 = nullptr;
    const float* ln_g = nullptr;
    const float* ln_b = nullptr;
    const float* b3 = nullptr;
};

struct evaluator {
    mact_file file;
    // sizes
    int64_t dim_word = 0, dim_pos = 0, text_hidden = 0, motion_hidden = 0, coemb = 0;
    int64_t mov_hidden = 0, mov_latent = 0, dim_pose = 0, max_text_len = 20, max_frames = 196, unit = 4;
    float   ln_eps = 1e-5f, slope = 0.2f;
    // movement encoder
    const float* conv0_w = nullptr; const float* conv0_b = nullptr;  // [mov_hidden][dim_pose-4][4]
    const float* conv1_w = nullptr; const float* conv1_b = nullptr;  // [mov_latent][mov_hidden][4]
    weight       mov_out; const float* mov_out_b = nullptr;
    // text encoder
    weight       pos_emb; const float* pos_emb_b = nullptr;
    weight       text_in; const float* text_in_b = nullptr;
    gru_weights  text_gru;
    head_weights text_head;
    // motion encoder
    weight       motion_in; const float* motion_in_b = nullptr;
    gru_weights  motion_gru;
    head_weights motion_head;
    // inputs
    const float* glove = nullptr;  // [n_words][dim_word]
    int64_t      n_words = 0;
    std::vector<double> mean, std;  // the evaluator's statistics (f64 when the container has them)
    vocabulary   vocab;
    std::unique_ptr<lexicon> lex;
    arena        scratch;
};

multiact_status evaluator_load(evaluator* ev, const char* path, bool use_mmap, bool verify, multiact_error* err);
void      evaluator_release(evaluator* ev);

// features: un-normalized [n_frames][dim_pose], 4 <= n_frames <= 196. The GRU
// reads floor(n_frames / 4) steps; the convolution sees the frames as given,
// zero-padded (in normalized space) to 196, as MDM feeds generated motions.
multiact_status motion_embedding(evaluator* ev, const float* features, int32_t n_frames, float* emb, multiact_error* err);
// Already-normalized, already-padded input [196][dim_pose] with the valid length
// m_len (a multiple of 4): exactly get_co_embeddings' motion branch.
multiact_status motion_embedding_normalized(evaluator* ev, const float* motion, int32_t m_len, float* emb,
                                      multiact_error* err);
multiact_status text_embedding(evaluator* ev, const text_input& in, float* emb, multiact_error* err);

// The internal evaluator of a public handle (eval_api.cpp), or null.
evaluator* evaluator_of(multiact_evaluator* ev);

}  // namespace multiact
