// api_model.cpp — the C API of multiact.hpp for status strings, models, text,
// sessions and the skeleton. Every entry point runs through guarded().
#include "api/guard.h"
#include "cpu/isa.h"
#include "model/model.h"
#include "model/motion.h"

using namespace multiact;

#define MULTIACT_STR2(x) #x
#define MULTIACT_STR(x) MULTIACT_STR2(x)
extern "C" const char* multiact_version_string(void) {
    return MULTIACT_STR(MULTIACT_VERSION_MAJOR) "." MULTIACT_STR(MULTIACT_VERSION_MINOR) "." MULTIACT_STR(MULTIACT_VERSION_PATCH);
}

extern "C" const char* multiact_kernel_name(void) { return multiact::isa::active().name; }

extern "C" const char* multiact_status_string(multiact_status st) {
    switch (st) {
        case MULTIACT_OK: return "ok";
        case MULTIACT_ERR_INVALID_ARG: return "invalid argument";
        case MULTIACT_ERR_IO: return "i/o error";
        case MULTIACT_ERR_FORMAT: return "malformed file";
        case MULTIACT_ERR_VERSION: return "unsupported format version";
        case MULTIACT_ERR_CHECKSUM: return "checksum mismatch";
        case MULTIACT_ERR_MODEL: return "model tensors or metadata do not match";
        case MULTIACT_ERR_OUT_OF_MEMORY: return "out of memory";
        case MULTIACT_ERR_TEXT: return "invalid prompt";
        case MULTIACT_ERR_CANCELLED: return "cancelled";
        case MULTIACT_ERR_UNSUPPORTED: return "unsupported";
        case MULTIACT_ERR_INTERNAL: return "internal error";
        case MULTIACT_STATUS_COUNT: break;
    }
    return "unknown status";
}

// ================================================================ model

extern "C" multiact_model_params multiact_model_default_params(void) {
    multiact_model_params p{};
    p.use_mmap = 1;
    p.verify_checksum = 1;
    return p;
}

extern "C" multiact_model* multiact_model_load(const char* path, const multiact_model_params* params, multiact_error* err) {
    return guarded_new<multiact_model>(err, "multiact_model_load", [&](multiact_model** out) {
        return model_load(path, params ? *params : multiact_model_default_params(), out, err);
    });
}

extern "C" void multiact_model_free(multiact_model* model) { delete model; }

extern "C" multiact_status multiact_model_get_info(const multiact_model* model, multiact_model_info* info) {
    if (!model || !info) return MULTIACT_ERR_INVALID_ARG;
    model_info(*model, info);
    return MULTIACT_OK;
}

// ================================================================ text

extern "C" multiact_status multiact_tokenize(const multiact_model* model, const char* text, int32_t* ids, int32_t* word_index,
                                             int32_t max_ids, int32_t* n_ids, multiact_error* err) {
    return guarded(err, "multiact_tokenize", [&]() { return tokenize(model, text, ids, word_index, max_ids, n_ids, err); });
}

extern "C" const char* multiact_token_text(const multiact_model* model, int32_t id) {
    return model ? model->tok.token(id) : nullptr;
}

extern "C" multiact_status multiact_find_word(const multiact_model* model, const char* prompt, const char* word,
                                              int32_t* token_index, multiact_error* err) {
    return guarded(err, "multiact_find_word", [&]() { return find_word(model, prompt, word, token_index, err); });
}

// ================================================================ session

extern "C" multiact_session_params multiact_session_default_params(void) {
    multiact_session_params p{};  // value-initialized: fields added later start at 0
    p.n_threads = 1;
    p.max_frames = MULTIACT_MAX_FRAMES;
    p.max_batch = 1;
    p.max_tokens = 64;
    p.max_guided_layer = 5;
    return p;
}

extern "C" multiact_session* multiact_session_create(const multiact_model* model, const multiact_session_params* params,
                                                     multiact_error* err) {
    return guarded_new<multiact_session>(err, "multiact_session_create", [&](multiact_session** out) {
        return session_create(model, params ? *params : multiact_session_default_params(), out, err);
    });
}

extern "C" void multiact_session_free(multiact_session* session) { session_free(session); }

extern "C" multiact_status multiact_session_memory(const multiact_session* session, multiact_memory_report* report) {
    if (!session || !report) return MULTIACT_ERR_INVALID_ARG;
    session_memory(*session, report);
    return MULTIACT_OK;
}

extern "C" multiact_status multiact_encode_text(multiact_session* session, const char* prompt, float* hidden,
                                                int32_t max_tokens, int32_t* n_tokens, multiact_error* err) {
    return guarded(err, "multiact_encode_text",
                   [&]() { return encode_text(session, prompt, hidden, max_tokens, n_tokens, err); });
}

// ================================================================ skeleton

extern "C" multiact_status multiact_features_to_joints(const float* features, int32_t n_frames, float* joints,
                                                       multiact_error* err) {
    if (!features) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_features_to_joints: features is null");
    if (!joints) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_features_to_joints: joints is null");
    if (n_frames < 1 || n_frames > (1 << 24))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_features_to_joints: n_frames %d is out of range (1..%d)",
                    (int)n_frames, 1 << 24);
    const uintptr_t fa = (uintptr_t)features, fb = fa + (uintptr_t)n_frames * N_FEATURES * sizeof(float);
    const uintptr_t ja = (uintptr_t)joints, jb = ja + (uintptr_t)n_frames * N_JOINTS * 3 * sizeof(float);
    if (fa < jb && ja < fb)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_features_to_joints: features and joints overlap");
    recover_from_ric(features, n_frames, joints);
    if (err) {
        err->status = MULTIACT_OK;
        err->message[0] = '\0';
    }
    return MULTIACT_OK;
}

extern "C" const char* multiact_joint_name(int32_t joint) {
    return joint >= 0 && joint < N_JOINTS ? joint_names[joint] : nullptr;
}

extern "C" int32_t multiact_joint_parent(int32_t joint) {
    return joint >= 0 && joint < N_JOINTS ? joint_parent[joint] : -1;
}
