// common.cpp — status strings, error formatting, type traits, reference Q8_0.
#include "core/common.h"

#include <cmath>

namespace multiact {

multiact_status fail(multiact_error* err, multiact_status st, const char* fmt, ...) {
    if (err) {
        err->status = st;
        va_list ap;
        va_start(ap, fmt);
        std::vsnprintf(err->message, sizeof(err->message), fmt, ap);
        va_end(ap);
    }
    return st;
}

const char* type_name(type t) {
    switch (t) {
        case TYPE_F32: return "f32";
        case TYPE_F16: return "f16";
        case TYPE_BF16: return "bf16";
        case TYPE_Q8_0: return "q8_0";
        case TYPE_COUNT: break;
    }
    return "?";
}

int64_t type_block_size(type t) { return t == TYPE_Q8_0 ? QK8_0 : 1; }

int64_t type_block_bytes(type t) {
    switch (t) {
        case TYPE_F32: return 4;
        case TYPE_F16: return 2;
        case TYPE_BF16: return 2;
        case TYPE_Q8_0: return (int64_t)sizeof(block_q8_0);
        case TYPE_COUNT: break;
    }
    return 0;
}

void quantize_row_q8_0_ref(const float* x, block_q8_0* y, int64_t n) {
    for (int64_t b = 0; b < n / QK8_0; b++) {
        const float* xb = x + b * QK8_0;
        float amax = 0.0f;
        for (int i = 0; i < QK8_0; i++) amax = std::fmax(amax, std::fabs(xb[i]));
        const float d = amax / 127.0f;
        const float id = d != 0.0f ? 1.0f / d : 0.0f;
        y[b].d = f32_to_f16(d);
        for (int i = 0; i < QK8_0; i++) y[b].qs[i] = (int8_t)std::lround(xb[i] * id);
    }
}

void dequantize_row_q8_0(const block_q8_0* x, float* y, int64_t n) {
    for (int64_t b = 0; b < n / QK8_0; b++) {
        const float d = f16_to_f32(x[b].d);
        for (int i = 0; i < QK8_0; i++) y[b * QK8_0 + i] = d * (float)x[b].qs[i];
    }
}

}  // namespace multiact

extern "C" const char* multiact_version_string(void) { return "0.1.0"; }
