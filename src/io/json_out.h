// json_out.h — joint positions as a compact JSON document:
//   {"fps":20,"n_frames":T,"joint_names":[...22],
//    "samples":[{"prompt":"...","seed":K,"joints":[[[x,y,z] x22] xT]}, ...]}
// Numbers are the shortest decimal that reads back as the same float32.
#pragma once

#include <string>

#include "core/common.h"

namespace multiact {

// joints: [n_samples][n_frames][22][3]; prompts: n_samples UTF-8 strings;
// seeds: n_samples (may be null: the field is then omitted).
multiact_status joints_json(const float* joints, int32_t n_samples, int32_t n_frames, const char* const* prompts,
                      const uint64_t* seeds, std::string* out, multiact_error* err);
// The same, written atomically to path.
multiact_status write_joints_json(const char* path, const float* joints, int32_t n_samples, int32_t n_frames,
                            const char* const* prompts, const uint64_t* seeds, multiact_error* err);

}  // namespace multiact
