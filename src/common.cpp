// common.cpp — status strings, error formatting, type traits, reference Q8_0.
#include "common.h"

#include <cmath>

namespace ma {

ma_status fail(ma_error* err, ma_status st, const char* fmt, ...) {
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

}  // namespace ma

extern "C" const char* ma_status_string(ma_status st) {
    switch (st) {
        case MA_OK: return "ok";
        case MA_ERR_INVALID_ARG: return "invalid argument";
        case MA_ERR_IO: return "i/o error";
        case MA_ERR_FORMAT: return "malformed file";
        case MA_ERR_VERSION: return "unsupported format version";
        case MA_ERR_CHECKSUM: return "checksum mismatch";
        case MA_ERR_MODEL: return "model tensors or metadata do not match";
        case MA_ERR_OUT_OF_MEMORY: return "out of memory";
        case MA_ERR_TEXT: return "invalid prompt";
        case MA_ERR_CANCELLED: return "cancelled";
        case MA_ERR_UNSUPPORTED: return "unsupported";
        case MA_STATUS_COUNT: break;
    }
    return "unknown status";
}

extern "C" const char* ma_version_string(void) { return "0.1.0"; }
