// bvh_write.h — one motion as a BVH file (Biovision hierarchy): the 22-joint
// HumanML3D tree, rest offsets and local rotations from model/rotations.h, as
// Z-X-Y Euler angles in degrees (docs/motion_export.md §4).
#pragma once

#include <string>

#include "core/common.h"

namespace multiact {

// Euler angles (degrees) with R = Rz(z) Rx(x) Ry(y) of unit quaternion q
// (w, x, y, z): zxy[0] = z, [1] = x, [2] = y. With prev (the previous frame's
// angles, or null), the solution and 360-degree turns nearest to it.
void quat_to_euler_zxy(const double q[4], const double* prev, double zxy[3]);

// The BVH text of joints [n_frames][22][3].
multiact_status bvh_text(const float* joints, int32_t n_frames, const multiact_bvh_params& params, std::string* out,
                         multiact_error* err);
// The same, written atomically to path.
multiact_status write_bvh(const char* path, const float* joints, int32_t n_frames, const multiact_bvh_params& params,
                          multiact_error* err);

}  // namespace multiact
