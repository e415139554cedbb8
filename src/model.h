// model.h — the structs behind the public handles ma_model / ma_session, and
// the internal generation entry point that the guided modes build on.
#pragma once

#include <string>

#include "arena.h"
#include "bert.h"
#include "common.h"
#include "mact.h"
#include "mdm.h"
#include "pool.h"
#include "schedule.h"
#include "tokenizer.h"

// Immutable after ma_model_load; every pointer below points into `file`.
struct ma_model {
    ma::mact_file  file;
    ma::tokenizer  tok;
    ma::bert_model bert;
    ma::mdm_model  mdm;
    ma::schedule   sched;          // cosine, mdm.diffusion_steps
    const float*   mean = nullptr; // motion.mean [263] (HumanML3D Mean.npy)
    const float*   std = nullptr;  // motion.std  [263]
    std::string    architecture;   // general.architecture
    ma::type       weight_type = ma::TYPE_F32;  // storage of the decoder matrices
    // FNV-1a 64 of the container CRC-32 (4 bytes LE) and file size (8 bytes LE).
    uint64_t       file_hash = 0;
};

struct ma_session {
    const ma_model*   model = nullptr;
    ma_session_params params{};
    ma::pool*         pool = nullptr;
    // `keep` holds what lives across the steps of one call (token ids, the
    // cross-attention text cache, x_t, x̂0, noise); reset at every call.
    // `scratch` is the per-step arena (BERT, one denoiser pass), reset every step.
    ma::arena keep;
    ma::arena scratch;
    // Guidance work arena (attention-guided modes); empty unless sized at session creation.
    ma::arena guide;
};

namespace ma {

// Bytes of the two arenas for these params (what ma_session_create reserves).
ma_status session_sizes(const ma_model& m, const ma_session_params& p, size_t* keep, size_t* scratch, ma_error* err);
// Bytes of the guidance arena (0 when p.max_guided_layer < 0; SIZE_MAX on overflow).
size_t session_guide_bytes(const ma_model& m, const ma_session_params& p);

// The per-call state a pre-step hook sees.
struct generate_state {
    ma_session*     session = nullptr;
    int32_t         B = 0, T = 0, N = 0;  // samples, frames, padded tokens
    const int32_t*  ids = nullptr;        // [B][N] padded token ids
    const uint8_t*  pad = nullptr;        // [B][N] non-zero = padding
    const int32_t*  n_ids = nullptr;      // [B] tokens per prompt
    const mdm_text* text = nullptr;       // cross-attention cache of the conditional branch
    float           guidance = 2.5f;
};

// Called before the model evaluation of every step with x_t [B][T][263]; may edit it.
struct generate_hook {
    ma_status (*pre_step)(void* user, const generate_state& g, int32_t t, float* x_t, ma_error* err) = nullptr;
    void* user = nullptr;
};

// ma_generate with an optional hook (null = plain CFG backbone).
ma_status generate_run(ma_session* s, const char* const* prompts, const uint64_t* seeds, int32_t n,
                       const ma_generate_params* params, const generate_hook* hook, float* features, float* joints,
                       ma_error* err);

}  // namespace ma
