// paramgate.h — the ParamGate rules (docs/paramgate.md): what the predictors of
// θ = (m, ℓ, t̂) need at generation time, written by `multiact calibrate`.
//
// A rules file is a .mact container (io/mact.h) read by the same validated
// reader as the models; docs/paramgate_format.md lists every key. In short:
//   general.architecture    str   "multiact_paramgate" (a model or evaluator is refused, and vice versa)
//   paramgate.version       u32   1, or 2 when the file has paramgate.step_rule (both are read)
//   paramgate.model_hash    u64   multiact_model_info.file_hash of the backbone it was calibrated for
//   paramgate.token_mode    u32   0 = action-detail, 1 = test-time scaling
//   paramgate.keep_backbone bool  keep the backbone motion as a candidate
//   paramgate.eta, .iters   f32, u32   φ = (η, r): η finite and >= 0, r in 0..10000
//   paramgate.layers        [i32] S (1..64 distinct, each 0..63)
//   paramgate.steps         [i32] T as t0 > t1 > … (1..64, each -1..999)
//   paramgate.kappa         [f32] |T| - 1 finite thresholds κ0 <= κ1 <= …:
//                                 err <= κ0 → t0, κ(i-1) < err <= κ(i) → t(i), else the last
//   paramgate.dim           u32   [CLS] width, 1..4096
//   paramgate.ref_layers    [i32] best layer of each reference (one of S), 0..65536 of them
//   paramgate.ref_prompts   [str] the reference prompts (UTF-8, at most 4096 bytes each)
//   paramgate.step_rule     u32   version 2 only, optional: φ's update, 0 = raw (also when absent), 1 = normalized
//   tensor paramgate.ref_emb      f16 [n_refs, dim] [CLS] embeddings (finite); absent when n_refs = 0
#pragma once

#include <string>
#include <vector>

#include "core/common.h"

namespace multiact {

constexpr uint32_t PARAMGATE_VERSION = 2;                  // newest paramgate.version read (1 and 2)
constexpr char     PARAMGATE_ARCH[] = "multiact_paramgate";  // general.architecture

struct paramgate_rules {
    uint64_t model_hash = 0;
    uint32_t token_mode = 0;     // 0 action-detail, 1 test-time scaling
    bool     keep_backbone = false;
    float    eta = 0.02f;
    int32_t  iters = 18;
    uint32_t step_rule = 0;      // 0 raw (x − η∇L), 1 normalized (guide/guidance.h); written as version 2
    std::vector<int32_t> layers;            // S
    std::vector<int32_t> steps;             // T, t0 > t1 > …
    std::vector<float>   kappa;             // |T| - 1 thresholds
    int32_t  dim = 0;                       // [CLS] width (the text encoder's)
    std::vector<std::string> ref_prompts;
    std::vector<int32_t> ref_layer;         // ℓ̄ of each reference
    std::vector<uint16_t> ref_emb;          // [n_refs][dim] f16

    int32_t n_refs() const { return (int32_t)ref_prompts.size(); }
    // Appends one reference (emb of `dim` floats, stored as f16).
    void add_reference(const std::string& prompt, int32_t best_layer, const float* emb);
    // Embedding of reference r (f16 → f32) into out[dim].
    void reference(int32_t r, float* out) const;
};

// Structural checks shared by the writer and the reader (counts, orders, ranges).
multiact_status paramgate_validate(const paramgate_rules& g, multiact_error* err);
// The .mact bytes of g (validated first).
multiact_status paramgate_serialize(const paramgate_rules& g, std::vector<uint8_t>* out, multiact_error* err);
// Parses and validates a rules file held in memory (any alignment): the
// container's every count, offset, shape and checksum, then every key.
multiact_status paramgate_parse(const void* data, size_t size, paramgate_rules* out, multiact_error* err);
multiact_status paramgate_read_file(const char* path, paramgate_rules* out, multiact_error* err);
multiact_status paramgate_write_file(const char* path, const paramgate_rules& g, multiact_error* err);

// t̂ from the backbone error through the thresholds (the paper's case formula).
int32_t paramgate_step(const paramgate_rules& g, float backbone_err);
// Nearest reference by L2 distance of [CLS] embeddings (lowest index on ties),
// -1 when there are no references. *dist gets the distance.
int32_t paramgate_nearest(const paramgate_rules& g, const float* cls, float* dist);

// The deviation measure as a callback, so generation can be driven by the T2M
// evaluator (the public API) or by any other scorer (tests).
struct deviation_scorer {
    multiact_status (*fn)(void* user, const char* const* prompts, const float* features, int32_t n, int32_t n_frames,
                    multiact_deviation* out, multiact_error* err) = nullptr;
    void* user = nullptr;
};

// multiact_generate_multiact with the scorer given explicitly.
multiact_status generate_multiact(multiact_session* session, const deviation_scorer& scorer, const multiact_paramgate* gate,
                            const char* prompt, uint64_t seed, const multiact_generate_params* params,
                            const multiact_multiact_params* mp, float* features, float* joints, multiact_multiact_report* report,
                            multiact_error* err);

}  // namespace multiact

struct multiact_paramgate {
    multiact::paramgate_rules rules;
};
