// attention_out.h — `multiact generate --attention-out DIR`: collects the
// cross-attention maps multiact_generate_guided reports for the chosen steps and
// writes, per sample s,
//   attention_sNN.npy   [n_steps][frames][tokens] f32, steps in the order run (t descending)
//   attention_sNN.png   one heatmap panel per step (tokens as rows, frames as columns)
// and steps.txt (one step per line, the .npy order) and tokens.txt (the
// WordPiece strings of [CLS] … [SEP], one per line).
#pragma once

#include <string>
#include <vector>

#include "multiact.hpp"

namespace cli {

struct attention_capture {
    int32_t n_samples = 0, n_frames = 0, n_tokens = 0;
    std::vector<int32_t> steps;  // exported steps, descending
    std::vector<int32_t> slot;   // per timestep t: index into steps, or -1
    std::vector<float>   maps;   // [n_samples][steps][n_frames][n_tokens]
    std::vector<uint8_t> got;    // [n_samples][steps]: a map arrived
    int32_t              bad_shape = 0;  // callbacks whose shape was not the expected one
};

// Buffers sized up front; steps may be in any order (unique, 0..diffusion_steps-1).
void attention_capture_init(attention_capture* c, int32_t n_samples, int32_t n_frames, int32_t n_tokens,
                            const std::vector<int32_t>& steps, int32_t diffusion_steps);
// multiact_attention_fn; user is the attention_capture.
void attention_collect(void* user, int32_t t, int32_t sample, const float* map, int32_t n_frames, int32_t n_tokens);

// Writes the files above into dir (which must exist), each atomically.
multiact_status write_attention(const std::string& dir, const attention_capture& c, const std::vector<std::string>& tokens,
                          bool png, std::vector<std::string>* written, multiact_error* err);

}  // namespace cli
