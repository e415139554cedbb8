// timeline_stitch.cpp — the per-step work of STMC (docs/timeline.md §3): slice
// the crops out of the whole-timeline x_t, and rebuild one whole-timeline x̂0
// from the crops' predictions per body part, DiffCollage style (nv-tlabs/stmc
// src/stmc.py combine_features_intervals; the 263-d part map of
// integration/stmc_mdm/bptools.py, "guoh3dfeats"). No allocation, one thread:
// a few additions per feature, next to a denoiser pass per crop.
#include <cstring>

#include "timeline/timeline.h"

namespace multiact {

namespace {

// Body part of each of the 22 HumanML3D joints (bptools.py MAPPING).
constexpr uint8_t k_joint_part[MULTIACT_N_JOINTS] = {
    TL_LEGS,     TL_LEGS,      TL_LEGS,      TL_SPINE,     TL_LEGS,     TL_LEGS,      // pelvis hips spine1 knees
    TL_SPINE,    TL_LEGS,      TL_LEGS,      TL_SPINE,     TL_LEGS,     TL_LEGS,      // spine2 ankles spine3 feet
    TL_HEAD,     TL_LEFT_ARM,  TL_RIGHT_ARM, TL_HEAD,      TL_LEFT_ARM, TL_RIGHT_ARM,  // neck collars head shoulders
    TL_LEFT_ARM, TL_RIGHT_ARM, TL_LEFT_ARM,  TL_RIGHT_ARM};                             // elbows wrists

struct tl_feature_map {
    uint8_t part[MULTIACT_N_FEATURES];
    int16_t idx[TL_PARTS][MULTIACT_N_FEATURES];  // features of each part, ascending
    int16_t count[TL_PARTS];
    tl_feature_map() {
        // root (0-3) and foot contacts (259-262): legs; ric (4 + 3(j-1)) and rot
        // (67 + 6(j-1)) of joints 1..21; local velocity (193 + 3j) of joints 0..21.
        for (int i = 0; i < 4; i++) part[i] = TL_LEGS;
        for (int j = 1; j < MULTIACT_N_JOINTS; j++) {
            for (int k = 0; k < 3; k++) part[4 + 3 * (j - 1) + k] = k_joint_part[j];
            for (int k = 0; k < 6; k++) part[67 + 6 * (j - 1) + k] = k_joint_part[j];
        }
        for (int j = 0; j < MULTIACT_N_JOINTS; j++)
            for (int k = 0; k < 3; k++) part[193 + 3 * j + k] = k_joint_part[j];
        for (int i = 259; i < 263; i++) part[i] = TL_LEGS;
        for (int p = 0; p < TL_PARTS; p++) count[p] = 0;
        for (int i = 0; i < MULTIACT_N_FEATURES; i++) idx[part[i]][count[part[i]]++] = (int16_t)i;
    }
};

const tl_feature_map& tl_fmap() {
    static const tl_feature_map m;
    return m;
}

}  // namespace

const uint8_t* tl_feature_parts() { return tl_fmap().part; }

void tl_gather(const tl_plan& plan, const float* x, float* xb) {
    const size_t F = MULTIACT_N_FEATURES;
    for (size_t c = 0; c < plan.crops.size(); c++)
        std::memcpy(xb + (size_t)plan.off[c] * F, x + (size_t)plan.crops[c].start * F, (size_t)plan.win[c] * F * sizeof(float));
}

void tl_stitch(const tl_plan& plan, const float* pred, float* x0) {
    const tl_feature_map& m = tl_fmap();
    const size_t F = MULTIACT_N_FEATURES;
    for (int p = 0; p < TL_PARTS; p++) {
        const int16_t* idx = m.idx[p];
        const int n = m.count[p];
        int32_t written = 0;  // frames [0, written) of this part already hold a sum
        for (const tl_piece& q : plan.pieces) {
            if (q.part != p) continue;
            const float* src = pred + (size_t)(plan.off[q.crop] + q.crop0) * F;
            for (int32_t f = q.out0; f < q.out1; f++) {
                const float* s = src + (size_t)(f - q.out0) * F;
                float* d = x0 + (size_t)f * F;
                if (q.sign < 0) {
                    for (int i = 0; i < n; i++) d[idx[i]] -= s[idx[i]];
                } else if (f < written) {
                    for (int i = 0; i < n; i++) d[idx[i]] += s[idx[i]];
                } else {
                    for (int i = 0; i < n; i++) d[idx[i]] = s[idx[i]];
                }
            }
            if (q.sign > 0 && q.out1 > written) written = q.out1;
        }
    }
    // The tail the last windows reach into has no prediction (STMC: 0 * x).
    if (plan.buffer_frames > plan.n_frames)
        std::memset(x0 + (size_t)plan.n_frames * F, 0, (size_t)(plan.buffer_frames - plan.n_frames) * F * sizeof(float));
}

}  // namespace multiact
