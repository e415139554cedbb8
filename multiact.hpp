// multiact.hpp — the one header a user of multiact includes.
//
// multiact turns a composite prompt ("a person walks backward while waving his
// right hand") into human motion with MDM + DistilBERT and MultiAct's
// inference-time attention guidance, on a CPU, with no dependencies.
//
// The header has two parts: a C API (C99 and C++, everything prefixed
// multiact_/MULTIACT_), and after it, for C++ only, thin owners and wrappers in
// namespace multiact (header-only, no exceptions of their own).
//
// Thread-safety contract
//   * multiact_model is immutable after multiact_model_load: share one across threads.
//   * multiact_session is mutable per-run state (arenas, thread pool, RNG): use one
//     session from one thread at a time; create one session per worker.
//   * multiact_evaluator holds scratch memory: one thread at a time.
//   * multiact_paramgate is immutable after load/create: share it.
//   * No global state: every callback and buffer belongs to a model or session.
//   * Same model + same seed + same params => bit-identical output, whatever
//     n_threads is.
//
// Lifetimes
//   * A session borrows its model: the model must outlive every session made from it.
//   * A paramgate owns everything it holds (it borrows nothing, not even the
//     model it was loaded for), but it is only meaningful with that model: use it
//     with sessions of the model whose file_hash it was checked against.
//   * An evaluator is standalone (owns its file and scratch).
//   * Strings returned by multiact_token_text live as long as the model;
//     multiact_paramgate_choice.neighbour_prompt lives as long as the gate;
//     multiact_status_string / multiact_version_string / multiact_kernel_name /
//     multiact_token_class_name / multiact_joint_name return static strings.
//   * Callbacks (progress, attention) are called only during the call that was
//     given them; the attention map pointer is valid only inside the callback.
//
// Conventions
//   * Every create/load has a matching free (free(NULL) is a no-op).
//   * Params structs are passed by const pointer; NULL means the defaults
//     (multiact_*_default_params). Outputs are caller-owned buffers.
//   * Functions that can fail return a multiact_status and, when given a non-null
//     multiact_error*, fill it with a message that names what is wrong; loaders and
//     creators return NULL on failure and fill *err the same way. Nothing aborts
//     on bad input and no C++ exception crosses this API.
//   * Enums in structs are C enums: int-sized (4 bytes) on every ABI the library
//     builds for (do not compile callers with -fshort-enums).
//
// Minimal use (C++ part)
//   multiact::model m;
//   multiact::result r = m.load("models/demo.mact");
//   if (!r) { fprintf(stderr, "%s\n", r.message.c_str()); return 1; }
//   multiact::session s;
//   if (!(r = s.create(m))) ...
//   std::vector<float> joints;  // [n_frames][22][3]
//   r = s.generate("a person walks backward while waving his right hand", 10, &joints);
//
// The same in C
//   multiact_error err;
//   multiact_model* m = multiact_model_load("models/demo.mact", NULL, &err);
//   if (!m) { fprintf(stderr, "%s\n", err.message); return 1; }
//   multiact_session* s = multiact_session_create(m, NULL, &err);
//   multiact_generate_params gp = multiact_generate_default_params();
//   float* joints = malloc(sizeof(float) * gp.n_frames * MULTIACT_N_JOINTS * 3);
//   const char* prompt = "a person walks backward while waving his right hand";
//   uint64_t seed = 10;
//   if (multiact_generate(s, &prompt, &seed, 1, &gp, NULL, joints, &err) != MULTIACT_OK) ...
//   multiact_session_free(s); multiact_model_free(m);
#pragma once

#include <stddef.h>
#include <stdint.h>

#define MULTIACT_VERSION_MAJOR 0
#define MULTIACT_VERSION_MINOR 3
#define MULTIACT_VERSION_PATCH 0

#define MULTIACT_N_FEATURES 263   // HumanML3D feature width
#define MULTIACT_N_JOINTS   22    // HumanML3D skeleton
#define MULTIACT_MAX_FRAMES 196   // 9.8 s at 20 fps
#define MULTIACT_FPS        20

#ifdef __cplusplus
extern "C" {
#endif

// ------------------------------------------------------------------ status
// Values are stable: append only.
typedef enum multiact_status {
    MULTIACT_OK                = 0,
    MULTIACT_ERR_INVALID_ARG   = 1,   // a parameter is out of range or null
    MULTIACT_ERR_IO            = 2,   // open/read/write failed
    MULTIACT_ERR_FORMAT        = 3,   // a file is malformed (bad magic, counts, offsets, truncation)
    MULTIACT_ERR_VERSION       = 4,   // a file format version this build does not read
    MULTIACT_ERR_CHECKSUM      = 5,   // stored checksum does not match the contents
    MULTIACT_ERR_MODEL         = 6,   // tensors/metadata missing or of the wrong shape/type
    MULTIACT_ERR_OUT_OF_MEMORY = 7,   // an arena or allocation is exhausted
    MULTIACT_ERR_TEXT          = 8,   // prompt is empty, not UTF-8, or too long
    MULTIACT_ERR_CANCELLED     = 9,   // the progress callback asked to stop
    MULTIACT_ERR_UNSUPPORTED   = 10,  // feature not compiled in / not available on this CPU
    MULTIACT_ERR_INTERNAL      = 11,  // an unexpected internal failure (the message names the function)
    MULTIACT_STATUS_COUNT
} multiact_status;

typedef struct multiact_error {
    multiact_status status;
    char      message[512];
} multiact_error;

const char* multiact_status_string(multiact_status st);
// "MAJOR.MINOR.PATCH" of the library that was linked (the macros above are the header's).
const char* multiact_version_string(void);
// Backend in use: "scalar", "avx2", "avx512", "avx512-vnni", "avx512-bf16", "neon" or "neon-dotprod"
// (the environment variable MULTIACT_KERNELS=<name> picks a lower usable one, for tests).
const char* multiact_kernel_name(void);

// ------------------------------------------------------------------ model
typedef struct multiact_model multiact_model;

// Arithmetic of the denoiser's step-loop matrices (multiact_model_params.compute).
#define MULTIACT_COMPUTE_STORAGE 0  // the storage type's own arithmetic (f32 FMAs, or Q8_0 int8 dots)
// bf16 dot products (VDPBF16PS where the CPU has AVX512-BF16, the same bits emulated
// elsewhere): activations and weights rounded to bf16, a bf16 copy of the MDM matrices
// made at load. f32, f16 and bf16 files; a Q8_0 file fails to load with it.
#define MULTIACT_COMPUTE_BF16 1

typedef struct multiact_model_params {
    int32_t use_mmap;         // map the file where the platform can (default 1)
    int32_t verify_checksum;  // check the container checksum at load (default 1)
    int32_t compute;          // MULTIACT_COMPUTE_STORAGE (0, default) or MULTIACT_COMPUTE_BF16; models only
} multiact_model_params;

multiact_model_params multiact_model_default_params(void);
// params may be NULL (defaults). Returns NULL on failure.
multiact_model* multiact_model_load(const char* path, const multiact_model_params* params, multiact_error* err);
void            multiact_model_free(multiact_model* model);

typedef struct multiact_model_info {
    char     architecture[64];  // e.g. "mdm.trans_dec+distilbert"
    char     weight_type[16];   // storage type of the matrices: f32/f16/bf16/q8_0
    int32_t  latent_dim, n_layers, n_heads, ff_size;     // MDM decoder
    int32_t  text_dim, text_layers, text_heads, text_ff;  // DistilBERT
    int32_t  vocab_size, max_positions;
    int32_t  diffusion_steps;
    uint64_t weights_bytes;     // bytes of tensor data
    uint64_t file_hash;         // identity of the container (ParamGate checks it)
    int32_t  compute;           // the multiact_model_params.compute it was loaded with
} multiact_model_info;

multiact_status multiact_model_get_info(const multiact_model* model, multiact_model_info* info);

// ------------------------------------------------------------------ text
// WordPiece ids of "[CLS] text [SEP]" exactly as Hugging Face's BertTokenizerFast
// (uncased). word_index (optional) receives, per id, the index of the
// whitespace/punctuation word it came from (-1 for [CLS]/[SEP]).
// Fails with MULTIACT_ERR_TEXT for invalid UTF-8, an empty prompt, or more than
// max_ids / the model's positions; *n_ids is the count needed either way.
multiact_status multiact_tokenize(const multiact_model* model, const char* text, int32_t* ids, int32_t* word_index,
                      int32_t max_ids, int32_t* n_ids, multiact_error* err);
// The vocabulary string of an id ("##ing" for a continuation), or NULL; owned by the model.
const char* multiact_token_text(const multiact_model* model, int32_t id);
// Index (into multiact_tokenize's ids, [CLS] = 0) of the first WordPiece of the
// first whole-word occurrence of `word` in the prompt, or -1 when the prompt
// does not contain it. `word` must be one word (MULTIACT_ERR_INVALID_ARG otherwise).
multiact_status multiact_find_word(const multiact_model* model, const char* prompt, const char* word, int32_t* token_index,
                                   multiact_error* err);

// ------------------------------------------------------------------ session
typedef struct multiact_session multiact_session;

// Progress: called after every diffusion step with step = steps completed
// (1..n_steps); return non-zero to cancel.
typedef int (*multiact_progress_fn)(int32_t step, int32_t n_steps, void* user);

typedef struct multiact_session_params {
    // 1 = no worker threads (default 1). Threads take the work in chunks, so one
    // that the OS deschedules holds the others up less; results never depend on it.
    int32_t n_threads;
    int32_t max_frames;  // largest n_frames this session will run (default 196)
    int32_t max_batch;   // largest number of prompts/seeds per call (default 1)
    int32_t max_tokens;  // largest token count incl. [CLS]/[SEP] (default 64)
    // Deepest decoder layer guidance may run through: -1 reserves no guidance
    // buffers; default 5 (MultiAct's layers); the model's last layer for A&E*.
    int32_t max_guided_layer;
    // Samples one guidance tape carries, 1..4 (0, the default: min(max_batch, 2)).
    // The samples of a guided call (test-time scaling's candidates among them)
    // share the tape's matrix products, with the same bits as one at a time;
    // each costs its own tape's memory (about 18 MiB at 120 frames, layers 0..5).
    int32_t max_guided_batch;
} multiact_session_params;

multiact_session_params multiact_session_default_params(void);
// Borrows model (it must outlive the session); params may be NULL (defaults).
multiact_session*       multiact_session_create(const multiact_model* model, const multiact_session_params* params,
                                                multiact_error* err);
void              multiact_session_free(multiact_session* session);

// Memory the session reserved up front; nothing is allocated after creation.
typedef struct multiact_memory_report {
    uint64_t weights_bytes;   // model tensors (mapped or read)
    uint64_t session_bytes;   // per-session arena: lives across steps
    uint64_t scratch_bytes;   // per-step arena, reset every step
    uint64_t session_peak;    // high-water marks observed so far
    uint64_t scratch_peak;
    uint64_t guide_bytes;     // guidance tape (values + gradients) and the transposed weights of its backward, 0 without guidance
    uint64_t guide_peak;
} multiact_memory_report;

multiact_status multiact_session_memory(const multiact_session* session, multiact_memory_report* report);

// DistilBERT last_hidden_state of one prompt: hidden[n_tokens][text_dim].
multiact_status multiact_encode_text(multiact_session* session, const char* prompt, float* hidden, int32_t max_tokens,
                         int32_t* n_tokens, multiact_error* err);

// ------------------------------------------------------------------ generation
// Called once per step and sample with the head-averaged cross-attention map
// A[n_frames][n_tokens] of decoder layer attention_layer, conditional pass, at
// the x_t from which that step's x̂0 is predicted (after any guidance). n_tokens
// counts the prompt's own tokens ([CLS] … [SEP], no padding). Exporting needs a
// session with max_guided_layer >= 0 (the maps live in its guidance arena).
typedef void (*multiact_attention_fn)(void* user, int32_t t, int32_t sample, const float* map, int32_t n_frames,
                                      int32_t n_tokens);

typedef struct multiact_generate_params {
    int32_t        n_frames;        // 1..196 (default 120 = 6 s)
    float          guidance_scale;  // classifier-free guidance s (default 2.5)
    // Optional injected noise for every sample of the batch, laid out
    // [batch][1 + diffusion_steps][n_frames][263] (normalized feature space):
    // index 0 is x_T, index 1 + k the noise drawn after step t = steps-1-k.
    const float*   noise;
    multiact_progress_fn progress;
    void*          progress_user;
    // Attention export (plain and guided generation alike).
    int32_t               attention_layer;  // default 5
    multiact_attention_fn attention;        // NULL = no export
    void*                 attention_user;
} multiact_generate_params;

multiact_generate_params multiact_generate_default_params(void);

// Generates one motion per (prompt, seed) pair, n of them in one batch.
// features (optional): [n][n_frames][263] un-normalized HumanML3D features.
// joints   (optional): [n][n_frames][22][3] positions in metres, Y up.
// Either output is written whole or not at all. params may be NULL (defaults).
multiact_status multiact_generate(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                      const multiact_generate_params* params, float* features, float* joints, multiact_error* err);

// ------------------------------------------------------------------ guidance
// Inference-time attention guidance (MultiAct, paper §3.2) and the baselines
// the paper compares against, on the same seeds as multiact_generate.
typedef enum multiact_mode {
    MULTIACT_MODE_BACKBONE = 0,  // MDM + CFG, no guidance
    MULTIACT_MODE_FIXED    = 1,  // MultiAct guidance with one θ = (token, layer, tstop) for every prompt
    MULTIACT_MODE_AANDE    = 2,  // Attend-and-Excite* (all layers, first steps, hinge on the max)
    MULTIACT_MODE_COUNT
} multiact_mode;

#define MULTIACT_MAX_GUIDED_TOKENS 8

// The update of one guidance iteration (docs/method.md, "Normalised step").
typedef enum multiact_step_rule {
    MULTIACT_STEP_GATE       = -1,  // multiact_multiact_params only: the blob's rule
    MULTIACT_STEP_RAW        = 0,   // x_t ← x_t − η ∇L (the paper; the default)
    // x_t ← x_t − η ‖x_t‖ ∇L / ‖∇L‖: η is the fraction of the sample's norm (Frobenius,
    // its [T][263] normalized features) x_t moves per iteration; ‖∇L‖ = 0 → no update.
    MULTIACT_STEP_NORMALIZED = 1
} multiact_step_rule;

typedef struct multiact_guidance_params {
    multiact_mode mode;          // default MULTIACT_MODE_BACKBONE
    // MultiAct θ and φ: L = (1/N) Σ_i (1 − A_ℓ[i, m])², x_t ← x_t − η ∇L, r times, at steps t > tstop.
    int32_t layer;         // ℓ (default 5)
    int32_t tstop;         // t̂ (default 47: guides t = 49, 48)
    int32_t n_tokens;      // guided tokens (1 = the paper; more = sum of their losses)
    int32_t tokens[MULTIACT_MAX_GUIDED_TOKENS];  // WordPiece indices into [CLS] … [SEP] ([CLS] = 0)
    const char* word;      // instead of tokens: a word of the prompt, guided at its first WordPiece
    // Optional [n][n_tokens]: a different token set per sample of the batch
    // (test-time scaling runs one candidate token per sample); overrides tokens/word.
    const int32_t* sample_tokens;
    float   eta;           // η (default 0.02); with MULTIACT_STEP_NORMALIZED a fraction of ‖x_t‖ per iteration
    int32_t iters;         // r (default 18)
    // Attend-and-Excite*: step = aande_scale · sqrt(linspace(1, 0.5, steps)[k]) for loop steps k < aande_steps,
    // refinement at k = 0/10/20 to scores 0.05/0.5/0.8 with at most aande_refine iterations.
    float   aande_scale;   // default 20
    int32_t aande_steps;   // default 25
    int32_t aande_refine;  // default 20
    multiact_step_rule step_rule;  // MultiAct's update (default MULTIACT_STEP_RAW, the paper's)
} multiact_guidance_params;

multiact_guidance_params multiact_guidance_default_params(void);

// multiact_generate with guidance. The session must have been created with
// max_guided_layer >= the deepest layer the mode runs (ℓ for MultiAct, all
// layers for A&E*); the guidance buffers are reserved at session creation.
// params and guidance may be NULL (defaults; the default guidance is the backbone).
multiact_status multiact_generate_guided(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                             const multiact_generate_params* params, const multiact_guidance_params* guidance, float* features,
                             float* joints, multiact_error* err);

// ------------------------------------------------------------------ timelines
// STMC timelines (Petrovich et al. 2024, nv-tlabs/stmc; docs/timeline.md): text
// intervals on body-part tracks, composed at every denoising step into one
// motion that may be longer than MULTIACT_MAX_FRAMES. Each interval becomes a
// crop (extended by half the overlap on each side), each transition gets one
// unconditional crop; all crops go through the denoiser as one CFG batch and
// their x̂0 are stitched per body part over the 263 features (DiffCollage).
// Frames: int(20 * seconds) as STMC; a timeline is shifted to start at 0.

// Body parts as bits (STMC's five; names via multiact_body_part_name).
typedef enum multiact_body_part {
    MULTIACT_BODY_LEFT_ARM  = 1,
    MULTIACT_BODY_RIGHT_ARM = 2,
    MULTIACT_BODY_LEGS      = 4,
    MULTIACT_BODY_HEAD      = 8,
    MULTIACT_BODY_SPINE     = 16,
    MULTIACT_BODY_ALL       = 31
} multiact_body_part;
#define MULTIACT_BODY_PARTS 5
// "left arm", "right arm", "legs", "head", "spine" for index 0..4 (bit 1 << index), else NULL.
const char* multiact_body_part_name(int32_t index);

typedef enum multiact_timeline_mode {
    MULTIACT_TIMELINE_STMC        = 0,  // spatio-temporal composition (default)
    MULTIACT_TIMELINE_ONETEXT     = 1,  // STMC's baseline: one sentence ("A and then B while C"), at most 196 frames
    MULTIACT_TIMELINE_SINGLETRACK = 2   // STMC's baseline: one track ("A while C" per piece), temporal stitching only
} multiact_timeline_mode;

typedef struct multiact_timeline multiact_timeline;

// An empty timeline / one read from STMC's format: one interval per line,
// "text # start # end # body part [# body part ...]" (seconds; parts: left arm,
// right arm, legs, head, spine; aliases torso, neck, left/right hand, left/right
// leg); blank lines are skipped. NULL on failure (the message names the line).
multiact_timeline* multiact_timeline_create(multiact_error* err);
multiact_timeline* multiact_timeline_parse(const char* text, multiact_error* err);
void               multiact_timeline_free(multiact_timeline* timeline);
// Adds one interval; parts is a mask of multiact_body_part, 0 = guessed from the
// words (left/right hand or arm, hands/arms, head; otherwise legs). Fails, and
// adds nothing, for an empty text or interval (end frame <= start frame), a
// negative start, an end past 600 s, or text that overlaps another on a body part.
multiact_status multiact_timeline_add(multiact_timeline* timeline, const char* text, double start_s, double end_s,
                                      uint32_t parts, multiact_error* err);
// The same from "START:END text [# part # part ...]", e.g. "0:4 a person walks forward".
multiact_status multiact_timeline_add_spec(multiact_timeline* timeline, const char* spec, multiact_error* err);

typedef struct multiact_timeline_interval {
    const char* text;        // owned by the timeline (or plan)
    double      start_s, end_s;
    int32_t     start, end;  // frames [start, end)
    uint32_t    parts;
} multiact_timeline_interval;

// Number of intervals (0 for NULL) and one of them, in the order added.
int32_t         multiact_timeline_count(const multiact_timeline* timeline);
multiact_status multiact_timeline_get_interval(const multiact_timeline* timeline, int32_t index,
                                               multiact_timeline_interval* out, multiact_error* err);

typedef struct multiact_timeline_params {
    multiact_timeline_mode mode;   // default MULTIACT_TIMELINE_STMC
    float   overlap_s;             // temporal overlap at transitions (default 0.5 s = 10 frames)
    // Frames every crop is evaluated on (all crops are one batch of equal length;
    // a crop's window starts at the crop and runs past it): 0 = the longest crop
    // (default); 196 = STMC's MDM integration; -1 = every crop on its own frames
    // (STMC's own denoiser, which masks the padding), one call per distinct length.
    int32_t window;
    float   guidance_scale;        // CFG s (default 2.5)
    // Optional injected noise [1 + diffusion_steps][buffer_frames][263]
    // (multiact_timeline_plan_info.buffer_frames; index 0 is x_T).
    const float*         noise;
    multiact_progress_fn progress;
    void*                progress_user;
} multiact_timeline_params;

multiact_timeline_params multiact_timeline_default_params(void);

// The plan of a timeline under params (what multiact_generate_timeline runs):
// checks the whole timeline (no uncovered gap, every crop at most 196 frames).
typedef struct multiact_timeline_plan multiact_timeline_plan;

typedef struct multiact_timeline_plan_info {
    int32_t n_frames;       // frames of the output motion
    int32_t window;         // frames of the longest crop's denoiser pass
    int32_t buffer_frames;  // frames of x_t (n_frames + the tail the last windows reach)
    int32_t n_crops;        // batch of one step: text crops + transitions
    int32_t n_transitions;
    int32_t n_intervals;    // intervals planned (the rewritten ones for onetext / singletrack)
} multiact_timeline_plan_info;

// params may be NULL (defaults). NULL on failure.
multiact_timeline_plan* multiact_timeline_plan_create(const multiact_timeline* timeline, const multiact_timeline_params* params,
                                                      multiact_error* err);
void            multiact_timeline_plan_free(multiact_timeline_plan* plan);
multiact_status multiact_timeline_plan_get_info(const multiact_timeline_plan* plan, multiact_timeline_plan_info* info);
// Planned interval index (0..n_intervals-1).
multiact_status multiact_timeline_plan_get_interval(const multiact_timeline_plan* plan, int32_t index,
                                                    multiact_timeline_interval* out, multiact_error* err);
// owners[n_frames][MULTIACT_BODY_PARTS]: the planned interval driving each part at each frame.
multiact_status multiact_timeline_plan_owners(const multiact_timeline_plan* plan, int32_t* owners, multiact_error* err);
// Crop index: first frame, frames used, planned interval (-1 = an unconditional transition crop).
multiact_status multiact_timeline_plan_get_crop(const multiact_timeline_plan* plan, int32_t index, int32_t* start,
                                                int32_t* length, int32_t* interval, multiact_error* err);

// One motion of the whole timeline for seed: features [n_frames][263]
// (un-normalized) and/or joints [n_frames][22][3], n_frames as the plan's. The
// session's n_threads and max_tokens apply; its max_frames / max_batch do not
// (the call sizes its own arenas from the plan, before the first step).
multiact_status multiact_generate_timeline(multiact_session* session, const multiact_timeline* timeline, uint64_t seed,
                                           const multiact_timeline_params* params, float* features, float* joints,
                                           multiact_error* err);
// ====================================================================== end of timelines

// ------------------------------------------------------------------ evaluator
// The T2M text-motion evaluator (Guo et al. 2022) and MultiAct's deviation
// measure (docs/method.md §3). An evaluator holds its own scratch: use one from
// one thread at a time.
typedef struct multiact_evaluator multiact_evaluator;

// params may be NULL (defaults). Returns NULL on failure.
multiact_evaluator* multiact_evaluator_load(const char* path, const multiact_model_params* params, multiact_error* err);
void          multiact_evaluator_free(multiact_evaluator* ev);

#define MULTIACT_EMBED_DIM 512
// Text embedding of a caption (GloVe + POS through TextEncoderBiGRUCo): emb[512].
multiact_status multiact_eval_text_embedding(multiact_evaluator* ev, const char* text, float* emb, multiact_error* err);
// Motion embedding of un-normalized HumanML3D features [n_frames][263]: emb[512].
multiact_status multiact_eval_motion_embedding(multiact_evaluator* ev, const float* features, int32_t n_frames, float* emb,
                                   multiact_error* err);

typedef struct multiact_deviation {
    float   dual;          // sqrt(prefix² + suffix²); the single distance when n_parts == 1
    float   prefix;        // MM-dist(prefix, motion)
    float   suffix;        // MM-dist(suffix, motion); 0 when n_parts == 1
    int32_t n_parts;       // 2: split at `split`; 1: no conjunction, the full prompt was scored
    char    split[8];      // "while", "as", "and" or ""
    int32_t prefix_end;    // byte offset where the prefix ends / the suffix begins in the prompt
    int32_t suffix_begin;
} multiact_deviation;

// err(y, x) of docs/method.md §3 for n motions (each [n_frames][263], un-normalized)
// of prompts[i]; out[n].
multiact_status multiact_eval_deviation(multiact_evaluator* ev, const char* const* prompts, const float* features, int32_t n,
                            int32_t n_frames, multiact_deviation* out, multiact_error* err);

// Width of the evaluator's embeddings (512 for the released T2M evaluator;
// smaller for test twins). Every emb buffer above holds this many floats.
int32_t multiact_evaluator_embed_dim(const multiact_evaluator* ev);
// Batched embeddings: texts[n] -> emb[n][dim]; features [n][n_frames][263] -> emb[n][dim].
multiact_status multiact_eval_text_embeddings(multiact_evaluator* ev, const char* const* texts, int32_t n, float* emb, multiact_error* err);
multiact_status multiact_eval_motion_embeddings(multiact_evaluator* ev, const float* features, int32_t n, int32_t n_frames, float* emb,
                                    multiact_error* err);
// The caption as the evaluator reads it: "word/POS word/POS ..." (HumanML3D's
// processed-token format, from the built-in tagger), NUL-terminated in out[cap].
multiact_status multiact_eval_caption_tokens(multiact_evaluator* ev, const char* text, char* out, size_t cap, multiact_error* err);

// Measures of docs/evaluator.md §7 on embeddings [n][dim] (rows of text i and motion i match).
// R-precision top-1/2/3 over consecutive batches of 32 (a last partial batch is
// dropped) and MM-dist (mean matched distance) over the same rows.
multiact_status multiact_eval_matching(const float* text_emb, const float* motion_emb, int32_t n, int32_t dim,
                           float r_precision[3], float* mm_dist, multiact_error* err);
// FID between two sets of motion embeddings.
multiact_status multiact_eval_fid(const float* a, int32_t na, const float* b, int32_t nb, int32_t dim, double* fid, multiact_error* err);
// Diversity: mean distance of rows idx_a[i], idx_b[i] (i < k); with null indexes,
// k pairs are drawn (without replacement in each draw, as np.random.choice) from seed.
multiact_status multiact_eval_diversity(const float* emb, int32_t n, int32_t dim, const int32_t* idx_a, const int32_t* idx_b,
                            int32_t k, uint64_t seed, float* out, multiact_error* err);

// recover_from_ric (MDM motion_process.py): features [n_frames][263] -> joints [n_frames][22][3].
multiact_status multiact_features_to_joints(const float* features, int32_t n_frames, float* joints, multiact_error* err);

// The HumanML3D skeleton: joint names ("pelvis", "left_hip", …; NULL outside
// 0..21) and the parent of each joint in the kinematic chain (-1 for the pelvis
// and outside 0..21).
const char* multiact_joint_name(int32_t joint);
int32_t     multiact_joint_parent(int32_t joint);

// ------------------------------------------------------------------ output files
// Every file below appears whole or not at all (written to a temporary file in
// the same folder, then renamed).

// Any bytes.
multiact_status multiact_write_file(const char* path, const void* data, size_t n, multiact_error* err);
// A C-order float32 .npy array of shape[ndim] (1 <= ndim <= 8).
multiact_status multiact_write_npy_f32(const char* path, const float* data, const int64_t* shape, int32_t ndim,
                                       multiact_error* err);
// Features [n][n_frames][263] as a float32 .npy of that shape.
multiact_status multiact_write_features_npy(const char* path, const float* features, int32_t n, int32_t n_frames,
                                            multiact_error* err);
// What MDM's sample/generate.py saves: dir/results.npy (a pickled dict with
// 'motion' [n_rows][22][3][n_frames], 'text', 'lengths', 'num_samples',
// 'num_repetitions'), dir/results.txt and dir/results_len.txt.
typedef struct multiact_results {
    const float*       joints;           // [n_rows][n_frames][22][3]
    int32_t            n_rows;           // row r*num_samples + s is repetition r of sample s
    int32_t            n_frames;
    const char* const* texts;            // n_rows UTF-8 strings
    const int64_t*     lengths;          // n_rows; NULL = n_frames for every row
    int32_t            num_samples;
    int32_t            num_repetitions;
} multiact_results;
multiact_status multiact_write_results_npy(const char* dir, const multiact_results* results, multiact_error* err);

// Joint positions as JSON: {"fps":20,"n_frames":T,"joint_names":[...22],
// "samples":[{"prompt":"...","seed":K,"joints":[[[x,y,z] x22] xT]}, ...]}, numbers
// the shortest decimal that reads back as the same float32. joints
// [n_samples][n_frames][22][3]; seeds may be NULL (the field is then omitted).
multiact_status multiact_write_joints_json(const char* path, const float* joints, int32_t n_samples, int32_t n_frames,
                                           const char* const* prompts, const uint64_t* seeds, multiact_error* err);

// ------------------------------------------------------------------ paramgate
// ParamGate (docs/method.md §4, paper §4.4): θ = (m, ℓ, t̂) per prompt from a rules
// blob written by `multiact calibrate`, and generation with it.

// Action-detail candidate tokens (docs/method.md §6), listed direction, manner,
// style, verb, body part; within a class in prompt order; each word once.
typedef enum multiact_token_class {
    MULTIACT_TOKEN_NONE      = 0,  // closed-class or unknown word: never a candidate
    MULTIACT_TOKEN_DIRECTION = 1,
    MULTIACT_TOKEN_MANNER    = 2,
    MULTIACT_TOKEN_STYLE     = 3,
    MULTIACT_TOKEN_VERB      = 4,
    MULTIACT_TOKEN_BODY      = 5
} multiact_token_class;

typedef struct multiact_action_token {
    char    word[32];    // lower-cased word (truncated to 31 bytes)
    int32_t index;       // WordPiece index of its first piece in [CLS] … [SEP]
    int32_t word_index;  // as multiact_tokenize's word_index
    multiact_token_class cls;
} multiact_action_token;

const char* multiact_token_class_name(multiact_token_class cls);  // "direction", "manner", "style", "verb", "body" or "-"
// The candidates of a prompt: *n_out = how many there are; min(max_out, *n_out) are written.
multiact_status multiact_action_tokens(const multiact_model* model, const char* prompt, multiact_action_token* out, int32_t max_out,
                           int32_t* n_out, multiact_error* err);
// Class of every word of the prompt (candidates or not), in prompt order; same counting as above.
multiact_status multiact_prompt_word_classes(const multiact_model* model, const char* prompt, multiact_action_token* out, int32_t max_out,
                                 int32_t* n_out, multiact_error* err);

typedef struct multiact_paramgate multiact_paramgate;

typedef enum multiact_token_mode {
    MULTIACT_TOKEN_MODE_GATE          = -1, // multiact_multiact_params only: the blob's mode
    MULTIACT_TOKEN_MODE_ACTION_DETAIL = 0,  // one candidate drawn under the seed (fast)
    MULTIACT_TOKEN_MODE_TTS           = 1   // test-time scaling: every candidate, keep the lowest err
} multiact_token_mode;

// Loads and checks a blob (magic, version, checksum, every count) and that it
// was calibrated for this model (multiact_model_info.file_hash) and its text
// width. The gate keeps no pointer to the model.
multiact_paramgate* multiact_paramgate_load(const char* path, const multiact_model* model, multiact_error* err);
void          multiact_paramgate_free(multiact_paramgate* gate);

// The rules a blob holds, as a caller describes them (what `multiact calibrate`
// fits). Every pointer is borrowed for the call only.
typedef struct multiact_paramgate_rules {
    uint64_t            model_hash;     // multiact_model_info.file_hash of the backbone
    multiact_token_mode token_mode;     // ACTION_DETAIL or TTS
    int32_t             keep_backbone;  // 1: the unguided motion is a candidate too
    float               eta;            // φ = (η, r)
    int32_t             iters;
    int32_t             n_layers;       // S
    const int32_t*      layers;
    int32_t             n_steps;        // T, t0 > t1 > …
    const int32_t*      steps;
    const float*        kappa;          // n_steps - 1 thresholds, κ0 <= κ1 <= …
    int32_t             dim;            // [CLS] width
    int32_t             n_refs;         // reference prompts
    const char* const*  ref_prompts;    // [n_refs]
    const int32_t*      ref_layers;     // [n_refs] best layer ℓ̄, each one of S
    const float*        ref_emb;        // [n_refs][dim] [CLS] embeddings (stored as IEEE half)
    multiact_step_rule  step_rule;      // φ's update rule: RAW (0, as zero-initialized) or NORMALIZED
} multiact_paramgate_rules;

// Checks rules and writes them as a blob (atomically).
multiact_status multiact_paramgate_write(const char* path, const multiact_paramgate_rules* rules, multiact_error* err);
// A gate built from rules in memory (checked as a loaded blob is, against no
// model): for evaluating rules before writing them.
multiact_paramgate* multiact_paramgate_create(const multiact_paramgate_rules* rules, multiact_error* err);
// t̂ for a backbone err through the thresholds.
int32_t multiact_paramgate_step(const multiact_paramgate* gate, float backbone_err);
// Nearest reference of a [CLS] embedding cls[dim] (the gate's dim): its index
// (lowest on ties; -1 without references or on bad arguments), *layer its ℓ̄ and
// *dist the L2 distance (each optional).
int32_t multiact_paramgate_nearest(const multiact_paramgate* gate, const float* cls, int32_t* layer, float* dist);

#define MULTIACT_PARAMGATE_MAX_SET 16
typedef struct multiact_paramgate_info {
    uint64_t model_hash;
    multiact_token_mode token_mode;      // the blob's defaults
    int32_t  keep_backbone;
    float    eta;                        // φ
    int32_t  iters;
    int32_t  n_layers, layers[MULTIACT_PARAMGATE_MAX_SET];  // S (first 16)
    int32_t  n_steps, steps[MULTIACT_PARAMGATE_MAX_SET];    // T, t0 > t1 > …
    float    kappa[MULTIACT_PARAMGATE_MAX_SET];             // n_steps - 1 thresholds
    int32_t  n_refs, dim;                             // reference prompts, [CLS] width
    multiact_step_rule step_rule;                     // φ's update rule (RAW for a version-1 blob)
} multiact_paramgate_info;

multiact_status multiact_paramgate_get_info(const multiact_paramgate* gate, multiact_paramgate_info* info);

#define MULTIACT_MAX_CANDIDATES 8
typedef struct multiact_paramgate_choice {
    int32_t token, layer, tstop;       // θ = (m, ℓ, t̂); token = the action-detail pick
    float   eta;                       // φ = (η, r) from the blob
    int32_t iters;
    int32_t neighbour;                 // nearest reference prompt (-1: the blob has none; ℓ = S[0])
    const char* neighbour_prompt;      // its text (owned by the gate, lives as long as it)
    float   neighbour_dist;            // L2 distance of the [CLS] embeddings
    float   backbone_err;              // the err t̂ was read from
    int32_t n_candidates;              // action-detail candidates (first MULTIACT_MAX_CANDIDATES)
    multiact_action_token candidates[MULTIACT_MAX_CANDIDATES];
    int32_t pick;                      // index of `token` in candidates (-1 when there are none)
    multiact_step_rule step_rule;      // φ's update rule from the blob
} multiact_paramgate_choice;

// θ for a prompt whose backbone motion scored backbone_err (multiact_eval_deviation's
// dual). Encodes the prompt on the session for its [CLS]; the action-detail
// pick is drawn from the first max_candidates candidates under the seed.
multiact_status multiact_paramgate_choose(multiact_session* session, const multiact_paramgate* gate, const char* prompt, float backbone_err,
                              uint64_t seed, int32_t max_candidates, multiact_paramgate_choice* out, multiact_error* err);

typedef struct multiact_multiact_params {
    multiact_token_mode token_mode;  // default MULTIACT_TOKEN_MODE_GATE (the blob's)
    int32_t keep_backbone;   // 1: the unguided motion is a candidate too (default 0)
    int32_t max_candidates;  // candidate tokens considered, 1..MULTIACT_MAX_CANDIDATES (default 4)
    // Test-time scaling only (an extension, off by default). -1 (default): every
    // candidate runs all 50 steps and the lowest err wins (the paper). k >= 0:
    // k steps after the last guided step (t = t̂ - k, clamped at 0) every
    // candidate's predicted x̂0 is scored, and only the winner is finished.
    int32_t early_decision;
    multiact_step_rule step_rule;  // default MULTIACT_STEP_GATE (the blob's rule); RAW or NORMALIZED overrides it
} multiact_multiact_params;

multiact_multiact_params multiact_multiact_default_params(void);

typedef struct multiact_multiact_report {
    multiact_paramgate_choice choice;        // θ as used (token = the winner's)
    multiact_deviation backbone;             // err of the unguided motion on the same seed
    int32_t n_tried;                   // guided generations run (1 for action-detail)
    int32_t tried_tokens[MULTIACT_MAX_CANDIDATES];
    // err of each candidate's motion; with an early decision, of its x̂0 at step early_step
    multiact_deviation tried[MULTIACT_MAX_CANDIDATES];
    int32_t winner;                    // index into tried, -1 = the backbone motion was kept
    float   err;                       // dual err of the returned motion
    multiact_token_mode token_mode;    // the mode that ran
    int32_t early_step;                // step t of the early decision, -1 = none (every candidate finished)
} multiact_multiact_report;

// MultiAct end to end for one prompt and seed: backbone → err → t̂; [CLS] → ℓ;
// token by action-detail or test-time scaling (all candidates as one batch of
// the same seed: the session needs max_batch >= max_candidates and
// max_guided_layer >= every layer of S). features [n_frames][263] and joints
// [n_frames][22][3] (each optional) get the chosen motion. A prompt without
// candidates returns the backbone motion (winner -1). params and mp may be NULL
// (defaults); the attention observer of params is not run in this mode.
multiact_status multiact_generate_multiact(multiact_session* session, multiact_evaluator* evaluator, const multiact_paramgate* gate,
                               const char* prompt, uint64_t seed, const multiact_generate_params* params,
                               const multiact_multiact_params* mp, float* features, float* joints,
                               multiact_multiact_report* report, multiact_error* err);

// ====================================================================== motion export (rotations, BVH)
// Joint rotations for rigs and robots, from the joint positions, and BVH files.
// Frames, units, joint order and the method: docs/motion_export.md. Every
// function here is a pure function of its arguments (thread-safe, no state).
//
// Source: the positions [n_frames][22][3] (what multiact_generate's joints and
// joints.json hold), not HumanML3D's 6D rotations (features 67..192): the
// dataset computed those from positions by a swing-only IK, so they carry no
// twist the positions lack, and the network predicts them separately from the
// positions, so rotations read from them would not reproduce the positions.
//
// Method: hierarchical IK on the 22-joint tree. The pelvis and spine3 take the
// rotation that best fits their rest child directions onto their children (hips
// and spine1 / collars and neck; least squares, Horn's quaternion method); every
// other joint with one child takes the shortest rotation ("swing") of its rest
// bone onto the bone, in its parent's frame. The hips and shoulders add a twist
// about the bone that puts the knee / elbow bend on the rest pole (knees bend
// backward, elbows forward); on a nearly straight limb (bend under ~5-15 deg)
// the twist holds its previous value, so limbs do not flip. Leaves (head, wrists,
// feet) keep the identity. Each joint's quaternion stays in the hemisphere of its
// previous frame (no sign flips).

typedef enum multiact_skeleton {
    // Rest pose from the motion: bone lengths averaged over its frames (along the
    // standard rest directions); the pelvis' and spine3's children averaged in
    // those joints' frames. FK then reproduces the positions up to the motion's
    // own bone-length variation.
    MULTIACT_SKELETON_MOTION   = 0,
    // A fixed adult of about 1.7 m (the demo world's skeleton) in a T-pose: every
    // bone's direction is reproduced, its length is the standard one.
    MULTIACT_SKELETON_STANDARD = 1
} multiact_skeleton;

// joints [n_frames][22][3] (metres, Y up) -> offsets [22][3]: rest offset of each
// joint from its parent in the parent's frame (the pelvis' is 0; at rest every
// rotation is the identity, the body faces +Z, its left is +X), rotations
// [n_frames][22][4]: local unit quaternions (w, x, y, z), joint's frame relative to
// its parent's (the pelvis' relative to the world), root [n_frames][3]: pelvis
// position. Caller buffers, no allocation. MULTIACT_ERR_INVALID_ARG for null
// buffers, n_frames < 1, a non-finite coordinate, a bone of zero length or a
// degenerate pelvis/spine3 frame (the message names the frame and joints).
multiact_status multiact_joints_to_rotations(const float* joints, int32_t n_frames, multiact_skeleton skeleton, float* offsets,
                                             float* rotations, float* root, multiact_error* err);
// Forward kinematics of the above: joints [n_frames][22][3] (quaternions are normalized first).
multiact_status multiact_rotations_to_joints(const float* offsets, const float* rotations, const float* root, int32_t n_frames,
                                             float* joints, multiact_error* err);

typedef enum multiact_units {
    MULTIACT_UNITS_METRES      = 0,
    MULTIACT_UNITS_CENTIMETRES = 1
} multiact_units;

typedef struct multiact_bvh_params {
    multiact_skeleton skeleton;  // default MULTIACT_SKELETON_MOTION
    multiact_units    units;     // default MULTIACT_UNITS_METRES
    // 1: every joint also gets Xposition Yposition Zposition channels holding its
    // offset from its parent on that frame, so the file reproduces the positions
    // exactly where the motion's bone lengths vary (generated motions are not
    // rigid); tools that drop joint translations see the rigid rest skeleton.
    // Default 0: rotations only below the root.
    int32_t           stretch;
} multiact_bvh_params;

multiact_bvh_params multiact_bvh_default_params(void);
// One motion joints [n_frames][22][3] as BVH: 20 fps (Frame Time 0.05), Y up, the
// 22 HumanML3D/SMPL joint names, rest pose = the offsets above, root channels
// Xposition Yposition Zposition Zrotation Xrotation Yrotation, every other joint
// Zrotation Xrotation Yrotation (degrees, R = Rz Rx Ry; each angle unwrapped to
// the previous frame's), with stretch Xposition Yposition Zposition before them.
// Written whole or not at all. params may be NULL.
multiact_status multiact_write_bvh(const char* path, const float* joints, int32_t n_frames, const multiact_bvh_params* params,
                                   multiact_error* err);
// ====================================================================== end of motion export

#ifdef __cplusplus
}  // extern "C"
#endif

// ====================================================================== C++ part
// (Left out of the library's own sources, which define MULTIACT_INTERNAL: the
// runtime's internal namespace is multiact too; the inline namespace keeps the
// symbols of these classes apart from it.)
#if defined(__cplusplus) && !defined(MULTIACT_INTERNAL)
// Owners that free what they hold (move-only; .get() gives the C handle for any
// call not wrapped here) and calls that report errors as multiact::result.
// Rule: every fallible call returns a result {status, message}; a false result
// leaves outputs unspecified. No exceptions are thrown by this code (only
// std::bad_alloc from std::string / std::vector growth, as the standard library does).
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace multiact {
inline namespace cxx {

struct result {
    multiact_status status = MULTIACT_OK;
    std::string     message;
    bool ok() const { return status == MULTIACT_OK; }
    explicit operator bool() const { return ok(); }
};

namespace detail {
inline result make_result(multiact_status st, const multiact_error& e) {
    result r;
    r.status = st;
    if (st != MULTIACT_OK) r.message = e.message[0] ? e.message : multiact_status_string(st);
    return r;
}
template <class T, void (*Free)(T*)>
class owner {
public:
    owner() = default;
    explicit owner(T* p) : p_(p) {}
    ~owner() { reset(); }
    owner(owner&& o) noexcept : p_(o.p_) { o.p_ = nullptr; }
    owner& operator=(owner&& o) noexcept {
        if (this != &o) { reset(); p_ = o.p_; o.p_ = nullptr; }
        return *this;
    }
    owner(const owner&) = delete;
    owner& operator=(const owner&) = delete;
    T* get() const { return p_; }
    explicit operator bool() const { return p_ != nullptr; }
    void reset(T* p = nullptr) { if (p_) Free(p_); p_ = p; }
    T* release() { T* p = p_; p_ = nullptr; return p; }
private:
    T* p_ = nullptr;
};
}  // namespace detail

class model : public detail::owner<multiact_model, multiact_model_free> {
public:
    result load(const char* path, const multiact_model_params* params = nullptr) {
        multiact_error e{};
        reset(multiact_model_load(path, params, &e));
        return detail::make_result(get() ? MULTIACT_OK : e.status, e);
    }
    result info(multiact_model_info* out) const {
        multiact_error e{};
        const multiact_status st = multiact_model_get_info(get(), out);
        if (st != MULTIACT_OK) std::snprintf(e.message, sizeof e.message, "multiact::model::info: no model or output");
        return detail::make_result(st, e);
    }
    // ids of "[CLS] text [SEP]" and, per id, its word index (optional).
    result tokenize(const char* text, std::vector<int32_t>* ids, std::vector<int32_t>* word_index = nullptr) const {
        multiact_error e{};
        int32_t n = 0;
        multiact_status st = multiact_tokenize(get(), text, nullptr, nullptr, 0, &n, &e);
        if (st != MULTIACT_OK && !(st == MULTIACT_ERR_TEXT && n > 0)) return detail::make_result(st, e);
        if (ids) ids->assign((size_t)n, 0);
        std::vector<int32_t> wi_local;
        std::vector<int32_t>& wi = word_index ? *word_index : wi_local;
        wi.assign((size_t)n, 0);
        std::vector<int32_t> ids_local;
        std::vector<int32_t>& out = ids ? *ids : ids_local;
        out.resize((size_t)n);
        st = multiact_tokenize(get(), text, out.data(), wi.data(), n, &n, &e);
        return detail::make_result(st, e);
    }
    const char* token_text(int32_t id) const { return multiact_token_text(get(), id); }
    result find_word(const char* prompt, const char* word, int32_t* token_index) const {
        multiact_error e{};
        return detail::make_result(multiact_find_word(get(), prompt, word, token_index, &e), e);
    }
};

// Borrows its model: the model must outlive the session.
class session : public detail::owner<multiact_session, multiact_session_free> {
public:
    result create(const model& m, const multiact_session_params* params = nullptr) {
        multiact_error e{};
        reset(multiact_session_create(m.get(), params, &e));
        return detail::make_result(get() ? MULTIACT_OK : e.status, e);
    }
    // One prompt and seed; joints / features (each optional) are resized to
    // [n_frames][22][3] / [n_frames][263].
    result generate(const char* prompt, uint64_t seed, std::vector<float>* joints, std::vector<float>* features = nullptr,
                    const multiact_generate_params* params = nullptr) {
        return generate_guided(prompt, seed, nullptr, joints, features, params);
    }
    result generate_guided(const char* prompt, uint64_t seed, const multiact_guidance_params* guidance,
                           std::vector<float>* joints, std::vector<float>* features = nullptr,
                           const multiact_generate_params* params = nullptr) {
        std::vector<const char*> p(1, prompt);
        std::vector<uint64_t> s(1, seed);
        return generate_batch(p, s, guidance, joints, features, params);
    }
    // prompts[i] with seeds[i] as one batch (n <= the session's max_batch); outputs [n][...].
    result generate_batch(const std::vector<const char*>& prompts, const std::vector<uint64_t>& seeds,
                          const multiact_guidance_params* guidance, std::vector<float>* joints,
                          std::vector<float>* features = nullptr, const multiact_generate_params* params = nullptr) {
        multiact_error e{};
        if (prompts.size() != seeds.size()) {
            std::snprintf(e.message, sizeof e.message, "multiact::session::generate: %zu prompts but %zu seeds",
                          prompts.size(), seeds.size());
            return detail::make_result(MULTIACT_ERR_INVALID_ARG, e);
        }
        const multiact_generate_params gp = params ? *params : multiact_generate_default_params();
        const size_t n = prompts.size(), T = gp.n_frames > 0 ? (size_t)gp.n_frames : 0;
        if (joints) joints->assign(n * T * MULTIACT_N_JOINTS * 3, 0.0f);
        if (features) features->assign(n * T * MULTIACT_N_FEATURES, 0.0f);
        const multiact_status st = multiact_generate_guided(get(), prompts.data(), seeds.data(), (int32_t)n, &gp, guidance,
                                                            features ? features->data() : nullptr,
                                                            joints ? joints->data() : nullptr, &e);
        return detail::make_result(st, e);
    }
};

class evaluator : public detail::owner<multiact_evaluator, multiact_evaluator_free> {
public:
    result load(const char* path, const multiact_model_params* params = nullptr) {
        multiact_error e{};
        reset(multiact_evaluator_load(path, params, &e));
        return detail::make_result(get() ? MULTIACT_OK : e.status, e);
    }
    // err(y, x) of one motion features [n_frames][263].
    result deviation(const char* prompt, const std::vector<float>& features, multiact_deviation* out) {
        multiact_error e{};
        const int32_t T = (int32_t)(features.size() / MULTIACT_N_FEATURES);
        return detail::make_result(multiact_eval_deviation(get(), &prompt, features.data(), 1, T, out, &e), e);
    }
};

// Tied to the model it was loaded for (but holds no pointer to it).
class paramgate : public detail::owner<multiact_paramgate, multiact_paramgate_free> {
public:
    result load(const char* path, const model& m) {
        multiact_error e{};
        reset(multiact_paramgate_load(path, m.get(), &e));
        return detail::make_result(get() ? MULTIACT_OK : e.status, e);
    }
    result create(const multiact_paramgate_rules& rules) {
        multiact_error e{};
        reset(multiact_paramgate_create(&rules, &e));
        return detail::make_result(get() ? MULTIACT_OK : e.status, e);
    }
    // MultiAct end to end for one prompt and seed (multiact_generate_multiact).
    result generate(session& s, evaluator& ev, const char* prompt, uint64_t seed, std::vector<float>* joints,
                    std::vector<float>* features = nullptr, multiact_multiact_report* report = nullptr,
                    const multiact_generate_params* params = nullptr, const multiact_multiact_params* mp = nullptr) const {
        multiact_error e{};
        const multiact_generate_params gp = params ? *params : multiact_generate_default_params();
        const size_t T = gp.n_frames > 0 ? (size_t)gp.n_frames : 0;
        if (joints) joints->assign(T * MULTIACT_N_JOINTS * 3, 0.0f);
        if (features) features->assign(T * MULTIACT_N_FEATURES, 0.0f);
        const multiact_status st =
            multiact_generate_multiact(s.get(), ev.get(), get(), prompt, seed, &gp, mp, features ? features->data() : nullptr,
                                       joints ? joints->data() : nullptr, report, &e);
        return detail::make_result(st, e);
    }
};

inline result write_paramgate(const char* path, const multiact_paramgate_rules& rules) {
    multiact_error e{};
    return detail::make_result(multiact_paramgate_write(path, &rules, &e), e);
}

// ---- motion export (rotations, BVH): see the C section of that name
struct rotations {
    std::vector<float> offsets;  // [22][3]
    std::vector<float> quats;    // [n_frames][22][4] (w, x, y, z)
    std::vector<float> root;     // [n_frames][3]
};
// joints [n_frames][22][3] (n_frames = joints.size() / 66).
inline result joints_to_rotations(const std::vector<float>& joints, multiact_skeleton skeleton, rotations* out) {
    multiact_error e{};
    const size_t T = joints.size() / (MULTIACT_N_JOINTS * 3);
    out->offsets.assign(MULTIACT_N_JOINTS * 3, 0.0f);
    out->quats.assign(T * MULTIACT_N_JOINTS * 4, 0.0f);
    out->root.assign(T * 3, 0.0f);
    return detail::make_result(multiact_joints_to_rotations(joints.data(), (int32_t)T, skeleton, out->offsets.data(),
                                                            out->quats.data(), out->root.data(), &e),
                               e);
}
inline result write_bvh(const char* path, const std::vector<float>& joints, const multiact_bvh_params* params = nullptr) {
    multiact_error e{};
    const int32_t T = (int32_t)(joints.size() / (MULTIACT_N_JOINTS * 3));
    return detail::make_result(multiact_write_bvh(path, joints.data(), T, params, &e), e);
}

}  // namespace cxx
}  // namespace multiact
#endif  // C++ part
