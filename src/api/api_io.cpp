// api_io.cpp — the C API of multiact.hpp for output files (implementation:
// src/io/npy, src/io/json_out). Every entry point runs through guarded().
#include "api/guard.h"
#include "io/json_out.h"
#include "io/npy.h"

using namespace multiact;

extern "C" multiact_status multiact_write_file(const char* path, const void* data, size_t n, multiact_error* err) {
    return guarded(err, "multiact_write_file", [&]() {
        if (!path || (n > 0 && !data)) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_file: null path or data");
        return write_file_atomic(path, data, n, err);
    });
}

extern "C" multiact_status multiact_write_npy_f32(const char* path, const float* data, const int64_t* shape, int32_t ndim,
                                                  multiact_error* err) {
    return guarded(err, "multiact_write_npy_f32", [&]() {
        if (!path || !data || !shape || ndim < 1 || ndim > 8)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_npy_f32: null path, data or shape, or ndim %d outside 1..8",
                        (int)ndim);
        return npy_write_f32(path, data, shape, (int)ndim, err);
    });
}

extern "C" multiact_status multiact_write_features_npy(const char* path, const float* features, int32_t n, int32_t n_frames,
                                                       multiact_error* err) {
    return guarded(err, "multiact_write_features_npy", [&]() {
        if (!path || !features || n < 1 || n_frames < 1)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_features_npy: null path or features, or %d x %d frames",
                        (int)n, (int)n_frames);
        const int64_t shape[3] = {n, n_frames, MULTIACT_N_FEATURES};
        return npy_write_f32(path, features, shape, 3, err);
    });
}

extern "C" multiact_status multiact_write_results_npy(const char* dir, const multiact_results* results, multiact_error* err) {
    return guarded(err, "multiact_write_results_npy", [&]() {
        if (!dir || !results) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_results_npy: null dir or results");
        results_data r;
        r.joints = results->joints;
        r.n_rows = results->n_rows;
        r.n_frames = results->n_frames;
        r.texts = results->texts;
        r.lengths = results->lengths;
        r.num_samples = results->num_samples;
        r.num_repetitions = results->num_repetitions;
        return results_write(dir, r, err);
    });
}

extern "C" multiact_status multiact_write_joints_json(const char* path, const float* joints, int32_t n_samples,
                                                      int32_t n_frames, const char* const* prompts, const uint64_t* seeds,
                                                      multiact_error* err) {
    return guarded(err, "multiact_write_joints_json", [&]() {
        if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_joints_json: path is null");
        return write_joints_json(path, joints, n_samples, n_frames, prompts, seeds, err);
    });
}
