// api_motion.cpp — the C API of multiact.hpp for motion export: joint rotations
// (src/model/rotations) and BVH files (src/io/bvh_write). Every entry point runs
// through guarded(); C enums are read as the integers a C caller stored.
#include <cmath>

#include "api/guard.h"
#include "io/bvh_write.h"
#include "model/motion.h"
#include "model/rotations.h"

using namespace multiact;

namespace {

bool overlap(const void* a, size_t na, const void* b, size_t nb) {
    const uintptr_t a0 = (uintptr_t)a, b0 = (uintptr_t)b;
    return a0 < b0 + nb && b0 < a0 + na;
}

multiact_status ok(multiact_error* err) {
    if (err) {
        err->status = MULTIACT_OK;
        err->message[0] = '\0';
    }
    return MULTIACT_OK;
}

multiact_status check_skeleton(int32_t v, const char* fn, multiact_error* err) {
    if (v != MULTIACT_SKELETON_MOTION && v != MULTIACT_SKELETON_STANDARD)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: skeleton %d is not MULTIACT_SKELETON_MOTION (0) or _STANDARD (1)", fn,
                    (int)v);
    return MULTIACT_OK;
}

}  // namespace

extern "C" multiact_status multiact_joints_to_rotations(const float* joints, int32_t n_frames, multiact_skeleton skeleton,
                                                        float* offsets, float* rotations, float* root, multiact_error* err) {
    const char* fn = "multiact_joints_to_rotations";
    return guarded(err, fn, [&]() {
        multiact_status st = check_skeleton(enum_value(skeleton), fn, err);
        if (st != MULTIACT_OK) return st;
        if (joints && offsets && rotations && root && n_frames >= 1 && n_frames <= (1 << 24)) {
            const size_t T = (size_t)n_frames, nj = T * N_JOINTS * 3 * 4;
            if (overlap(joints, nj, offsets, N_JOINTS * 3 * 4) || overlap(joints, nj, rotations, T * N_JOINTS * 4 * 4) ||
                overlap(joints, nj, root, T * 3 * 4) || overlap(offsets, N_JOINTS * 3 * 4, rotations, T * N_JOINTS * 4 * 4) ||
                overlap(offsets, N_JOINTS * 3 * 4, root, T * 3 * 4) || overlap(rotations, T * N_JOINTS * 4 * 4, root, T * 3 * 4))
                return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: the joints, offsets, rotations and root buffers overlap", fn);
        }
        st = joints_to_rotations(joints, n_frames, (multiact_skeleton)enum_value(skeleton), offsets, rotations, root, err);
        return st == MULTIACT_OK ? ok(err) : st;
    });
}

extern "C" multiact_status multiact_rotations_to_joints(const float* offsets, const float* rotations, const float* root,
                                                        int32_t n_frames, float* joints, multiact_error* err) {
    const char* fn = "multiact_rotations_to_joints";
    return guarded(err, fn, [&]() {
        if (!offsets || !rotations || !root || !joints)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: offsets, rotations, root or joints is null", fn);
        if (n_frames < 1 || n_frames > (1 << 24))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: n_frames %d is outside 1..%d", fn, (int)n_frames, 1 << 24);
        const size_t T = (size_t)n_frames, nj = T * N_JOINTS * 3 * 4;
        if (overlap(joints, nj, offsets, N_JOINTS * 3 * 4) || overlap(joints, nj, rotations, T * N_JOINTS * 4 * 4) ||
            overlap(joints, nj, root, T * 3 * 4))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: joints overlaps an input buffer", fn);
        for (size_t i = 0; i < N_JOINTS * 3; i++)
            if (!std::isfinite(offsets[i])) return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: offset %zu is not finite", fn, i);
        for (size_t i = 0; i < T * 3; i++)
            if (!std::isfinite(root[i])) return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: root value %zu is not finite", fn, i);
        for (size_t i = 0; i < T * N_JOINTS; i++) {
            const float* q = rotations + i * 4;
            const double n = (double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2] + (double)q[3] * q[3];
            if (!std::isfinite(n) || !(n > 1e-12))
                return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: frame %zu, joint %s: the quaternion is zero or not finite", fn,
                            i / N_JOINTS, joint_names[i % N_JOINTS]);
        }
        rotations_to_joints(offsets, rotations, root, n_frames, joints);
        return ok(err);
    });
}

extern "C" multiact_bvh_params multiact_bvh_default_params(void) {
    multiact_bvh_params p;
    std::memset(&p, 0, sizeof p);
    p.skeleton = MULTIACT_SKELETON_MOTION;
    p.units = MULTIACT_UNITS_METRES;
    return p;
}

extern "C" multiact_status multiact_write_bvh(const char* path, const float* joints, int32_t n_frames,
                                              const multiact_bvh_params* params, multiact_error* err) {
    const char* fn = "multiact_write_bvh";
    return guarded(err, fn, [&]() {
        const multiact_bvh_params p = params ? *params : multiact_bvh_default_params();
        multiact_status st = check_skeleton(enum_value(p.skeleton), fn, err);
        if (st != MULTIACT_OK) return st;
        const int32_t u = enum_value(p.units);
        if (u != MULTIACT_UNITS_METRES && u != MULTIACT_UNITS_CENTIMETRES)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: units %d is not MULTIACT_UNITS_METRES (0) or _CENTIMETRES (1)", fn, (int)u);
        if (p.stretch != 0 && p.stretch != 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: stretch %d is not 0 or 1", fn, (int)p.stretch);
        if (!path || !*path) return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: path is null or empty", fn);
        st = write_bvh(path, joints, n_frames, p, err);
        return st == MULTIACT_OK ? ok(err) : st;
    });
}
