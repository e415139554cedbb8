// rotations.h — joint positions -> local joint rotations on the HumanML3D
// 22-joint tree (hierarchical IK), and the forward kinematics back.
// docs/motion_export.md describes the frames, the rest pose and the method.
//
// Source: the joint positions (recover_from_ric of features 0..66), not the
// 6D rotations of features 67..192. Those were made from positions by a
// swing-only IK against t2m_raw_offsets (HumanML3D motion_process.py; our
// world/features.py), so they hold no twist the positions lack, and the
// network predicts them separately from the positions: rotations taken from
// them would not reproduce the positions that joints.json and the pictures show.
#pragma once

#include "core/common.h"

namespace multiact {

// Standard skeleton: rest offset child - parent, metres, in the parent's rest
// frame (Y up, facing +Z, left +X): the demo world's adult (world/skeleton.py)
// with the arms out sideways (T-pose).
extern const float standard_offsets[MULTIACT_N_JOINTS][3];

// joints [T][22][3] -> offsets [22][3] (rest pose), quats [T][22][4] local
// unit quaternions (w, x, y, z), root [T][3] (pelvis position). Uses only the
// stack; checks every input value and reports degenerate frames.
multiact_status joints_to_rotations(const float* joints, int32_t n_frames, multiact_skeleton skeleton, float* offsets,
                                    float* quats, float* root, multiact_error* err);

// Forward kinematics: joints[T][22][3] from offsets, quats (normalized here) and root.
void rotations_to_joints(const float* offsets, const float* quats, const float* root, int32_t n_frames, float* joints);

// Rotation of quaternion q (w, x, y, z) applied to v, in double.
void quat_rotate(const double q[4], const double v[3], double out[3]);
void quat_mul(const double a[4], const double b[4], double out[4]);

}  // namespace multiact
