// multiact_mode.h — `multiact generate --paramgate BLOB --evaluator E
// --token-mode action-detail|tts`: ParamGate picks θ per prompt (and per seed
// for the token), prints what it chose and why. cmd_generate calls
// add_multiact_options() for the options and run_multiact() instead of its
// guided call when multiact_requested().
#pragma once

#include <string>
#include <vector>

#include "multiact.hpp"
#include "args.h"

namespace cli {

struct multiact_options {
    std::string paramgate, evaluator;
    std::string token_mode;       // "" = the blob's; "action-detail" or "tts"
    bool        keep_backbone = false;
    long long   candidates = 4;   // 1..MULTIACT_MAX_CANDIDATES
    long long   early = -1;       // --early-decision K (tts): -1 = off, the paper's full run of every candidate
    int         step_rule = -1;   // --step-rule of cmd_generate: -1 = the blob's, 0 raw, 1 normalized
    int32_t     guided_batch = 0; // --guided-batch of cmd_generate: samples per guidance tape, 0 = up to 2
};

// --paramgate, --evaluator, --token-mode, --keep-backbone, --candidates, --early-decision.
void add_multiact_options(std::vector<option>* opts, multiact_options* o);
bool multiact_requested(const multiact_options& o);
// Checks that need no files: --paramgate and --evaluator come together, a known token mode.
bool check_multiact_options(const multiact_options& o, std::string* why);

// Generates one motion per seed (features [n][T][263], joints [n][T][22][3],
// resized here) with ParamGate and prints, per seed, θ and the reasons on
// stdout. Creates its own session (max_batch = candidates, guidance buffers
// for the blob's layers). Returns 0, 1 (failure) or 130 (cancelled).
int run_multiact(multiact_model* model, const multiact_options& o, const std::string& prompt,
                 const std::vector<uint64_t>& seeds, int32_t n_frames, float guidance, int32_t threads,
                 std::vector<float>* features, std::vector<float>* joints);

}  // namespace cli
