// motion.cpp — skeleton tables and recover_from_ric (docs/backbone.md §8.2, §8.5).
#include "model/motion.h"

#include <cmath>

#include "core/mathf.h"

namespace multiact {

const char* const joint_names[N_JOINTS] = {
    "pelvis",        "left_hip",       "right_hip",      "spine1",     "left_knee",   "right_knee",
    "spine2",        "left_ankle",     "right_ankle",    "spine3",     "left_foot",   "right_foot",
    "neck",          "left_collar",    "right_collar",   "head",       "left_shoulder", "right_shoulder",
    "left_elbow",    "right_elbow",    "left_wrist",     "right_wrist",
};

const int joint_parent[N_JOINTS] = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19};

const kin_chain kinematic_chain[N_CHAINS] = {
    {5, {0, 2, 5, 8, 11, 0}},
    {5, {0, 1, 4, 7, 10, 0}},
    {6, {0, 3, 6, 9, 12, 15}},
    {5, {9, 14, 17, 19, 21, 0}},
    {5, {9, 13, 16, 18, 20, 0}},
};

int joint_side(int joint) {
    if (joint < 0 || joint >= N_JOINTS) return 0;
    const char* n = joint_names[joint];
    if (n[0] == 'l') return -1;
    if (n[0] == 'r') return 1;
    return 0;
}

namespace {

// torch.cross(a, b): (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0).
inline void cross(const float a[3], const float b[3], float out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

// quaternion.py qrot: v + 2 * (w * (u x v) + u x (u x v)), evaluated in that order.
inline void qrot(const float q[4], const float v[3], float out[3]) {
    const float u[3] = {q[1], q[2], q[3]};
    float uv[3], uuv[3];
    cross(u, v, uv);
    cross(u, uv, uuv);
    for (int k = 0; k < 3; k++) {
        const float wuv = q[0] * uv[k];
        const float s = wuv + uuv[k];
        const float s2 = 2.0f * s;
        out[k] = v[k] + s2;
    }
}

}  // namespace

void recover_from_ric(const float* features, int32_t n_frames, float* joints) {
    // torch's CPU cumsum accumulates float in double and rounds each output.
    double ang_acc = 0.0;
    double pos_acc[3] = {0.0, 0.0, 0.0};
    for (int32_t t = 0; t < n_frames; t++) {
        const float* f = features + (size_t)t * N_FEATURES;
        // r_rot_ang[t] = cumsum of rot_vel shifted right by one.
        if (t > 0) ang_acc += (double)features[(size_t)(t - 1) * N_FEATURES + 0];
        const float ang = (float)ang_acc;
        // qinv(q) = q * (1, -1, -1, -1) with q = (cos a, 0, sin a, 0).
        float sa, ca;
        mathf::sincos_f(ang, &sa, &ca);  // own sin/cos, rounded once: the same on every target
        const float qi[4] = {ca * 1.0f, 0.0f * -1.0f, sa * -1.0f, 0.0f * -1.0f};

        float rp[3] = {0.0f, 0.0f, 0.0f};
        if (t > 0) {
            const float* fp = features + (size_t)(t - 1) * N_FEATURES;
            rp[0] = fp[1];
            rp[2] = fp[2];
        }
        float rr[3];
        qrot(qi, rp, rr);
        float root[3];
        for (int k = 0; k < 3; k++) {
            pos_acc[k] += (double)rr[k];
            root[k] = (float)pos_acc[k];
        }
        root[1] = f[3];

        float* out = joints + (size_t)t * N_JOINTS * 3;
        out[0] = root[0];
        out[1] = root[1];
        out[2] = root[2];
        for (int j = 1; j < N_JOINTS; j++) {
            const float* v = f + 4 + 3 * (j - 1);
            float r[3];
            qrot(qi, v, r);
            out[3 * j + 0] = r[0] + root[0];
            out[3 * j + 1] = r[1];
            out[3 * j + 2] = r[2] + root[2];
        }
    }
}

}  // namespace multiact
