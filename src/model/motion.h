// motion.h — the HumanML3D 22-joint skeleton and recover_from_ric
// (MDM motion_process.py; facts in docs/backbone.md §8).
#pragma once

#include "core/common.h"

namespace multiact {

constexpr int N_JOINTS   = MULTIACT_N_JOINTS;
constexpr int N_FEATURES = MULTIACT_N_FEATURES;

// Joint names in index order (humanml_utils.py).
extern const char* const joint_names[N_JOINTS];
// Parent of each joint implied by t2m_kinematic_chain; -1 for the pelvis.
extern const int joint_parent[N_JOINTS];

// t2m_kinematic_chain: 5 chains, drawn as polylines.
constexpr int N_CHAINS = 5;
struct kin_chain {
    int n;
    int joints[6];
};
extern const kin_chain kinematic_chain[N_CHAINS];

// Body side of a joint: -1 left, +1 right, 0 centre (pelvis, spine, neck, head).
int joint_side(int joint);

// features [n_frames][263] -> joints [n_frames][22][3] (metres, Y up).
// Same operation order as the PyTorch code (qinv, qrot, double-accumulated
// cumsum as torch's CPU kernel does), so f32 results match it to rounding.
// Needs no memory beyond the output; features and joints must not overlap.
void recover_from_ric(const float* features, int32_t n_frames, float* joints);

}  // namespace multiact
