// multiact.hpp — the one header a user of multiact includes.
//
// multiact turns a composite prompt ("a person walks backward while waving his
// right hand") into human motion with MDM + DistilBERT and MultiAct's
// inference-time attention guidance, on a CPU, with no dependencies.
//
// Thread-safety contract
//   * multiact_model is immutable after multiact_model_load: share one across threads.
//   * multiact_session is mutable per-run state (arenas, thread pool, RNG): use one
//     session from one thread at a time; create one session per worker.
//   * No global state: every callback and buffer belongs to a model or session.
//   * Same model + same seed + same params => bit-identical output, whatever
//     n_threads is.
//
// Minimal use
//   multiact_error err;
//   multiact_model* m = multiact_model_load("models/demo.mact", multiact_model_default_params(), &err);
//   if (!m) { fprintf(stderr, "%s\n", err.message); return 1; }
//   multiact_session* s = multiact_session_create(m, multiact_session_default_params(), &err);
//   multiact_generate_params gp = multiact_generate_default_params();
//   std::vector<float> joints(gp.n_frames * MULTIACT_N_JOINTS * 3);
//   const char* prompt = "a person walks backward while waving his right hand";
//   uint64_t seed = 10;
//   if (multiact_generate(s, &prompt, &seed, 1, &gp, nullptr, joints.data(), &err) != MULTIACT_OK) ...
//   multiact_session_free(s); multiact_model_free(m);
//
// Every create/load has a matching free. Functions that can fail return an
// multiact_status and, when given a non-null multiact_error*, fill it with a message that
// names what is wrong. Nothing aborts on bad input.
#pragma once

#include <stddef.h>
#include <stdint.h>

#define MULTIACT_VERSION_MAJOR 0
#define MULTIACT_VERSION_MINOR 1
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
    MULTIACT_STATUS_COUNT
} multiact_status;

typedef struct multiact_error {
    multiact_status status;
    char      message[512];
} multiact_error;

const char* multiact_status_string(multiact_status st);
const char* multiact_version_string(void);
// Compiled kernel set, e.g. "avx2+fma", "avx512", "neon", "scalar".
const char* multiact_kernel_name(void);

// ------------------------------------------------------------------ model
typedef struct multiact_model multiact_model;

typedef struct multiact_model_params {
    int use_mmap;         // map the file where the platform can (default 1)
    int verify_checksum;  // check the container checksum at load (default 1)
} multiact_model_params;

multiact_model_params multiact_model_default_params(void);
multiact_model*       multiact_model_load(const char* path, multiact_model_params params, multiact_error* err);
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
// The vocabulary string of an id ("##ing" for a continuation), or NULL.
const char* multiact_token_text(const multiact_model* model, int32_t id);

// ------------------------------------------------------------------ session
typedef struct multiact_session multiact_session;

// Progress: called after every diffusion step with step = steps completed
// (1..n_steps); return non-zero to cancel.
typedef int (*multiact_progress_fn)(int32_t step, int32_t n_steps, void* user);

typedef struct multiact_session_params {
    int32_t n_threads;   // 1 = no worker threads (default 1)
    int32_t max_frames;  // largest n_frames this session will run (default 196)
    int32_t max_batch;   // largest number of prompts/seeds per call (default 1)
    int32_t max_tokens;  // largest token count incl. [CLS]/[SEP] (default 64)
    // Deepest decoder layer guidance may run through: -1 reserves no guidance
    // buffers; default 5 (MultiAct's layers); the model's last layer for A&E*.
    int32_t max_guided_layer;
} multiact_session_params;

multiact_session_params multiact_session_default_params(void);
multiact_session*       multiact_session_create(const multiact_model* model, multiact_session_params params, multiact_error* err);
void              multiact_session_free(multiact_session* session);

// Memory the session reserved up front; nothing is allocated after creation.
typedef struct multiact_memory_report {
    uint64_t weights_bytes;   // model tensors (mapped or read)
    uint64_t session_bytes;   // per-session arena: lives across steps
    uint64_t scratch_bytes;   // per-step arena, reset every step
    uint64_t session_peak;    // high-water marks observed so far
    uint64_t scratch_peak;
    uint64_t guide_bytes;     // guidance tape (values + gradients), 0 without guidance
    uint64_t guide_peak;
} multiact_memory_report;

multiact_status multiact_session_memory(const multiact_session* session, multiact_memory_report* report);

// DistilBERT last_hidden_state of one prompt: hidden[n_tokens][text_dim].
multiact_status multiact_encode_text(multiact_session* session, const char* prompt, float* hidden, int32_t max_tokens,
                         int32_t* n_tokens, multiact_error* err);

// ------------------------------------------------------------------ generation
typedef struct multiact_generate_params {
    int32_t        n_frames;        // 1..196 (default 120 = 6 s)
    float          guidance_scale;  // classifier-free guidance s (default 2.5)
    // Optional injected noise for every sample of the batch, laid out
    // [batch][1 + diffusion_steps][n_frames][263] (normalized feature space):
    // index 0 is x_T, index 1 + k the noise drawn after step t = steps-1-k.
    const float*   noise;
    multiact_progress_fn progress;
    void*          progress_user;
} multiact_generate_params;

multiact_generate_params multiact_generate_default_params(void);

// Generates one motion per (prompt, seed) pair, n of them in one batch.
// features (optional): [n][n_frames][263] un-normalized HumanML3D features.
// joints   (optional): [n][n_frames][22][3] positions in metres, Y up.
// Either output is written whole or not at all.
multiact_status multiact_generate(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                      const multiact_generate_params* params, float* features, float* joints, multiact_error* err);

// ------------------------------------------------------------------ guidance
// Inference-time attention guidance (MultiAct, paper §3.3) and the baselines
// the paper compares against, on the same seeds as multiact_generate.
typedef enum multiact_mode {
    MULTIACT_MODE_BACKBONE = 0,  // MDM + CFG, no guidance
    MULTIACT_MODE_FIXED    = 1,  // MultiAct guidance with one θ = (token, layer, tstop) for every prompt
    MULTIACT_MODE_AANDE    = 2,  // Attend-and-Excite* (all layers, first steps, hinge on the max)
    MULTIACT_MODE_COUNT
} multiact_mode;

#define MULTIACT_MAX_GUIDED_TOKENS 8

// Called once per step and sample with the head-averaged cross-attention map
// A[n_frames][n_tokens] of decoder layer attention_layer, conditional pass, at
// the x_t from which that step's x̂0 is predicted (after any guidance).
typedef void (*multiact_attention_fn)(void* user, int32_t t, int32_t sample, const float* map, int32_t n_frames,
                                int32_t n_tokens);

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
    float   eta;           // η (default 0.02)
    int32_t iters;         // r (default 18)
    // Attend-and-Excite*: step = aande_scale · sqrt(linspace(1, 0.5, steps)[k]) for loop steps k < aande_steps,
    // refinement at k = 0/10/20 to scores 0.05/0.5/0.8 with at most aande_refine iterations.
    float   aande_scale;   // default 20
    int32_t aande_steps;   // default 25
    int32_t aande_refine;  // default 20
    // Attention export (any mode, also the backbone).
    int32_t         attention_layer;  // default 5
    multiact_attention_fn attention;        // null = no export
    void*           attention_user;
} multiact_guidance_params;

multiact_guidance_params multiact_guidance_default_params(void);

// multiact_generate with guidance. The session must have been created with
// max_guided_layer >= the deepest layer the mode runs (ℓ for MultiAct, all
// layers for A&E*); the guidance buffers are reserved at session creation.
multiact_status multiact_generate_guided(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                             const multiact_generate_params* params, const multiact_guidance_params* guidance, float* features,
                             float* joints, multiact_error* err);

// ------------------------------------------------------------------ evaluator
// The T2M text-motion evaluator (Guo et al. 2022) and MultiAct's deviation
// measure (multiact.md §3). An evaluator holds its own scratch: use one from
// one thread at a time.
typedef struct multiact_evaluator multiact_evaluator;

multiact_evaluator* multiact_evaluator_load(const char* path, multiact_model_params params, multiact_error* err);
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

// err(y, x) of multiact.md §3 for n motions (each [n_frames][263], un-normalized)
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

// Measures of evaluator.md §7 on embeddings [n][dim] (rows of text i and motion i match).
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

// ------------------------------------------------------------------ paramgate
// ParamGate (multiact.md §4, paper §4.4): θ = (m, ℓ, t̂) per prompt from a rules
// blob written by `multiact calibrate`, and generation with it.

// Action-detail candidate tokens (multiact.md §6), listed direction, manner,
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
    int32_t cls;         // multiact_token_class
} multiact_action_token;

const char* multiact_token_class_name(int32_t cls);  // "direction", "manner", "style", "verb", "body" or "-"
// The candidates of a prompt: *n_out = how many there are; min(max_out, *n_out) are written.
multiact_status multiact_action_tokens(const multiact_model* model, const char* prompt, multiact_action_token* out, int32_t max_out,
                           int32_t* n_out, multiact_error* err);
// Class of every word of the prompt (candidates or not), in prompt order; same counting as above.
multiact_status multiact_prompt_word_classes(const multiact_model* model, const char* prompt, multiact_action_token* out, int32_t max_out,
                                 int32_t* n_out, multiact_error* err);

typedef struct multiact_paramgate multiact_paramgate;

typedef enum multiact_token_mode {
    MULTIACT_TOKEN_MODE_ACTION_DETAIL = 0,  // one candidate drawn under the seed (fast)
    MULTIACT_TOKEN_MODE_TTS           = 1   // test-time scaling: every candidate, keep the lowest err
} multiact_token_mode;

// Loads and checks a blob (magic, version, checksum, every count) and that it
// was calibrated for this model (multiact_model_info.file_hash) and its text width.
multiact_paramgate* multiact_paramgate_load(const char* path, const multiact_model* model, multiact_error* err);
void          multiact_paramgate_free(multiact_paramgate* gate);

#define MULTIACT_PARAMGATE_MAX_SET 16
typedef struct multiact_paramgate_info {
    uint64_t model_hash;
    int32_t  token_mode, keep_backbone;  // the blob's defaults
    float    eta;                        // φ
    int32_t  iters;
    int32_t  n_layers, layers[MULTIACT_PARAMGATE_MAX_SET];  // S (first 16)
    int32_t  n_steps, steps[MULTIACT_PARAMGATE_MAX_SET];    // T, t0 > t1 > …
    float    kappa[MULTIACT_PARAMGATE_MAX_SET];             // n_steps - 1 thresholds
    int32_t  n_refs, dim;                             // reference prompts, [CLS] width
} multiact_paramgate_info;

multiact_status multiact_paramgate_get_info(const multiact_paramgate* gate, multiact_paramgate_info* info);

#define MULTIACT_MAX_CANDIDATES 8
typedef struct multiact_paramgate_choice {
    int32_t token, layer, tstop;       // θ = (m, ℓ, t̂); token = the action-detail pick
    float   eta;                       // φ = (η, r) from the blob
    int32_t iters;
    int32_t neighbour;                 // nearest reference prompt (-1: the blob has none; ℓ = S[0])
    const char* neighbour_prompt;      // its text (owned by the gate)
    float   neighbour_dist;            // L2 distance of the [CLS] embeddings
    float   backbone_err;              // the err t̂ was read from
    int32_t n_candidates;              // action-detail candidates (first MULTIACT_MAX_CANDIDATES)
    multiact_action_token candidates[MULTIACT_MAX_CANDIDATES];
    int32_t pick;                      // index of `token` in candidates (-1 when there are none)
} multiact_paramgate_choice;

// θ for a prompt whose backbone motion scored backbone_err (multiact_eval_deviation's
// dual). Encodes the prompt on the session for its [CLS]; the action-detail
// pick is drawn from the first max_candidates candidates under the seed.
multiact_status multiact_paramgate_choose(multiact_session* session, const multiact_paramgate* gate, const char* prompt, float backbone_err,
                              uint64_t seed, int32_t max_candidates, multiact_paramgate_choice* out, multiact_error* err);

typedef struct multiact_multiact_params {
    int32_t token_mode;      // multiact_token_mode, or -1 = the blob's (default -1)
    int32_t keep_backbone;   // 1: the unguided motion is a candidate too (default 0)
    int32_t max_candidates;  // candidate tokens considered, 1..MULTIACT_MAX_CANDIDATES (default 4)
} multiact_multiact_params;

multiact_multiact_params multiact_multiact_default_params(void);

typedef struct multiact_multiact_report {
    multiact_paramgate_choice choice;        // θ as used (token = the winner's)
    multiact_deviation backbone;             // err of the unguided motion on the same seed
    int32_t n_tried;                   // guided generations run (1 for action-detail)
    int32_t tried_tokens[MULTIACT_MAX_CANDIDATES];
    multiact_deviation tried[MULTIACT_MAX_CANDIDATES];
    int32_t winner;                    // index into tried, -1 = the backbone motion was kept
    float   err;                       // dual err of the returned motion
    int32_t token_mode;                // the mode that ran
} multiact_multiact_report;

// MultiAct end to end for one prompt and seed: backbone → err → t̂; [CLS] → ℓ;
// token by action-detail or test-time scaling (all candidates as one batch of
// the same seed: the session needs max_batch >= max_candidates and
// max_guided_layer >= every layer of S). features [n_frames][263] and joints
// [n_frames][22][3] (each optional) get the chosen motion. A prompt without
// candidates returns the backbone motion (winner -1).
multiact_status multiact_generate_multiact(multiact_session* session, multiact_evaluator* evaluator, const multiact_paramgate* gate,
                               const char* prompt, uint64_t seed, const multiact_generate_params* params,
                               const multiact_multiact_params* mp, float* features, float* joints,
                               multiact_multiact_report* report, multiact_error* err);

#ifdef __cplusplus
}  // extern "C"
#endif
