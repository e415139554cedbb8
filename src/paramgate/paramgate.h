// paramgate.h — the ParamGate rules blob (multiact.md §4): what the predictors
// of θ = (m, ℓ, t̂) need at generation time, written by `multiact calibrate`.
//
// File layout (all integers little-endian, floats IEEE binary32):
//   header, 32 bytes:
//     char[4] magic "MAPG"; u32 version (1)
//     u64 model_hash      multiact_model_info.file_hash of the backbone it was calibrated for
//     u64 payload_size    bytes after the header; header + payload == file size
//     u32 crc             CRC-32 (zlib's crc32) of the payload
//     u32 reserved (0)
//   payload, read in this order:
//     u32 token_mode      0 = action-detail, 1 = test-time scaling
//     u32 flags           bit 0: keep the backbone motion as a candidate; other bits 0
//     f32 eta; u32 iters  φ = (η, r): η finite and >= 0, r in 0..10000
//     u32 n_layers (1..64)  i32 layers[n_layers]            S, each 0..63, distinct
//     u32 n_steps (1..64)   i32 steps[n_steps]              T as t0 > t1 > …, each -1..999
//     f32 kappa[n_steps - 1]   κ0 <= κ1 <= … (finite): err <= κ0 → t0, κ(i-1) < err <= κ(i) → t(i), else last
//     u32 dim (1..4096)     u32 n_refs (0..65536)
//     n_refs references:    i32 best_layer (one of S); u32 text_len (0..4096); text bytes (the prompt)
//     f16 emb[n_refs][dim]  [CLS] embedding of each reference, IEEE half (finite)
//   The payload must end exactly after the embeddings.
#pragma once

#include <string>
#include <vector>

#include "core/common.h"

namespace multiact {

constexpr uint32_t PARAMGATE_VERSION = 1;
constexpr size_t   PARAMGATE_HEADER = 32;

struct paramgate_rules {
    uint64_t model_hash = 0;
    uint32_t token_mode = 0;     // 0 action-detail, 1 test-time scaling
    bool     keep_backbone = false;
    float    eta = 0.02f;
    int32_t  iters = 18;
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
// The blob bytes of g (validated first).
multiact_status paramgate_serialize(const paramgate_rules& g, std::vector<uint8_t>* out, multiact_error* err);
// Parses and validates a blob; every count and length is checked against the
// bytes that remain, the checksum before anything is interpreted.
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
