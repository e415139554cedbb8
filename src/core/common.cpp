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

namespace {
void f32_row(const void* row, float* y, int64_t n) { std::memcpy(y, row, sizeof(float) * (size_t)n); }
template <float (*cvt)(uint16_t)>
void half_row(const void* row, float* y, int64_t n) {
    const uint8_t* b = static_cast<const uint8_t*>(row);
    for (int64_t j = 0; j < n; j++) {
        uint16_t h;
        std::memcpy(&h, b + 2 * j, 2);
        y[j] = cvt(h);
    }
}
void q8_0_row(const void* row, float* y, int64_t n) { dequantize_row_q8_0(static_cast<const block_q8_0*>(row), y, n); }

const type_traits kTraits[TYPE_COUNT] = {
    {"f32", 1, 4, f32_row},
    {"f16", 1, 2, half_row<f16_to_f32>},
    {"bf16", 1, 2, half_row<bf16_to_f32>},
    {"q8_0", QK8_0, (int64_t)sizeof(block_q8_0), q8_0_row},
};
const type_traits kUnknown = {"?", 1, 0, nullptr};
}  // namespace

const type_traits& type_info(type t) { return (uint32_t)t < TYPE_COUNT ? kTraits[t] : kUnknown; }

void dequantize_row(type t, const void* row, float* y, int64_t n) {
    const type_traits& tt = type_info(t);
    if (tt.to_f32) tt.to_f32(row, y, n);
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
