// model.h — the structs behind the public handles multiact_model / multiact_session,
// their internal constructors (the C API in src/api/ wraps them), and the
// internal generation entry point that the guided modes build on. Functions
// here may throw std::bad_alloc; the C API catches it.
#pragma once

#include <string>

#include "core/arena.h"
#include "text/bert.h"
#include "core/common.h"
#include "io/mact.h"
#include "model/mdm.h"
#include "core/pool.h"
#include "model/schedule.h"
#include "text/tokenizer.h"

namespace multiact { struct guide_tweights; }

// Immutable after multiact_model_load; every pointer below points into `file`.
struct multiact_model {
    multiact::mact_file  file;
    multiact::tokenizer  tok;
    multiact::bert_model bert;
    multiact::mdm_model  mdm;
    multiact::schedule   sched;          // cosine, mdm.diffusion_steps
    const float*   mean = nullptr; // motion.mean [263] (HumanML3D Mean.npy)
    const float*   std = nullptr;  // motion.std  [263]
    std::string    architecture;   // general.architecture
    multiact::type       weight_type = multiact::TYPE_F32;  // storage of the decoder matrices
    // FNV-1a 64 of the container CRC-32 (4 bytes LE) and file size (8 bytes LE).
    uint64_t       file_hash = 0;
};

struct multiact_session {
    const multiact_model*   model = nullptr;
    multiact_session_params params{};
    multiact::pool*         pool = nullptr;
    // `keep` holds what lives across the steps of one call (token ids, the
    // cross-attention text cache, x_t, x̂0, noise); reset at every call.
    // `scratch` is the per-step arena (BERT, one denoiser pass), reset every step.
    multiact::arena keep;
    multiact::arena scratch;
    // Guidance work arena (attention-guided modes); empty unless sized at session creation.
    multiact::arena guide;
    // Transposed weight copies of the guidance backward (guide/tweights.h), in
    // guide_w (reserved at session creation); built at the first guided call
    // (session_guidance_weights), so a session that never guides never touches
    // them. null for f32 models, without guidance, or before that call.
    multiact::arena guide_w;
    const multiact::guide_tweights* tw = nullptr;
};

namespace multiact {

// *out = a new model (check arguments, read, validate).
multiact_status model_load(const char* path, const multiact_model_params& params, multiact_model** out, multiact_error* err);
void model_info(const multiact_model& model, multiact_model_info* info);
multiact_status tokenize(const multiact_model* model, const char* text, int32_t* ids, int32_t* word_index, int32_t max_ids,
                         int32_t* n_ids, multiact_error* err);
// multiact_find_word: *token_index = first WordPiece of `word` in the prompt or -1.
multiact_status find_word(const multiact_model* model, const char* prompt, const char* word, int32_t* token_index,
                          multiact_error* err);

multiact_status session_create(const multiact_model* model, const multiact_session_params& params, multiact_session** out,
                               multiact_error* err);
void session_free(multiact_session* session);
void session_memory(const multiact_session& session, multiact_memory_report* report);
multiact_status encode_text(multiact_session* session, const char* prompt, float* hidden, int32_t max_tokens,
                            int32_t* n_tokens, multiact_error* err);

// Bytes of the two arenas for these params (what multiact_session_create reserves).
multiact_status session_sizes(const multiact_model& m, const multiact_session_params& p, size_t* keep, size_t* scratch, multiact_error* err);
// Builds the session's transposed guidance weights if it has room for them and has
// not built them yet (the first guided call does this, before its first step).
multiact_status session_guidance_weights(multiact_session* s, multiact_error* err);
// Samples one guidance tape carries in a session of p: min(max_batch, max_guided_batch or GUIDE_DEFAULT_SEQS).
int32_t session_guide_seqs(const multiact_session_params& p);
// Bytes of the guidance arena (0 when p.max_guided_layer < 0; SIZE_MAX on overflow).
size_t session_guide_bytes(const multiact_model& m, const multiact_session_params& p);

// The per-call state a pre-step hook sees.
struct generate_state {
    multiact_session*     session = nullptr;
    int32_t         B = 0, T = 0, N = 0;  // samples, frames, padded tokens
    const int32_t*  ids = nullptr;        // [B][N] padded token ids
    const uint8_t*  pad = nullptr;        // [B][N] non-zero = padding
    const int32_t*  n_ids = nullptr;      // [B] tokens per prompt
    const mdm_text* text = nullptr;       // cross-attention cache of the conditional branch
    float           guidance = 2.5f;
};

// Called before the model evaluation of every step with x_t [B][T][263]; may edit it.
struct generate_hook {
    multiact_status (*pre_step)(void* user, const generate_state& g, int32_t t, float* x_t, multiact_error* err) = nullptr;
    void* user = nullptr;
    int32_t t_start = -1;  // >= 0: resume at this step, pre_step supplying x_t there (sampler.h)
};

// multiact_generate with an optional hook (null = plain CFG backbone). The
// attention observer of params is not run here (generate_guided runs it).
multiact_status generate_run(multiact_session* s, const char* const* prompts, const uint64_t* seeds, int32_t n,
                       const multiact_generate_params* params, const generate_hook* hook, float* features, float* joints,
                       multiact_error* err);

// multiact_generate_guided (guide/generate_guided.cpp): params and guidance
// non-null; runs the attention observer of params when set.
multiact_status generate_guided(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                                const multiact_generate_params* params, const multiact_guidance_params* guidance,
                                float* features, float* joints, multiact_error* err);

}  // namespace multiact
