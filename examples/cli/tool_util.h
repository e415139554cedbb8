// tool_util.h — the few helpers the tool's drawing and fitting code share: an
// error setter like the library's, and the skeleton read through the public API.
#pragma once

#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "multiact.hpp"

namespace cli {

constexpr int N_JOINTS = MULTIACT_N_JOINTS;

// Sets *err (if non-null) and returns st.
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
inline multiact_status fail(multiact_error* err, multiact_status st, const char* fmt, ...) {
    if (err) {
        err->status = st;
        va_list ap;
        va_start(ap, fmt);
        std::vsnprintf(err->message, sizeof(err->message), fmt, ap);
        va_end(ap);
    }
    return st;
}

// Body side of a joint from its name: -1 left, +1 right, 0 centre.
inline int joint_side(int joint) {
    const char* n = multiact_joint_name(joint);
    if (!n) return 0;
    if (!std::strncmp(n, "left_", 5)) return -1;
    if (!std::strncmp(n, "right_", 6)) return 1;
    return 0;
}

}  // namespace cli
