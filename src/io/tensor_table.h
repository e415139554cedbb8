// tensor_table.h — declarative model loading: a loader lists the tensors
// (and integer metadata) it needs as tables, and one routine checks each row
// against a .mact file, naming the tensor or key and what is wrong.
#pragma once

#include <initializer_list>
#include <string>

#include "io/mact.h"

namespace multiact {

// One tensor: name (after the table's prefix), exact shape, allowed storage
// types, and where it goes: a 2-D kernel weight or an f32 pointer.
struct tensor_entry {
    const char*   name = nullptr;
    int           ndim = 0;
    int64_t       shape[4] = {0, 0, 0, 0};
    uint32_t      types = TYPES_F32;
    weight*       w = nullptr;
    const float** f = nullptr;
};

// A matrix [rows, cols] of any storage type (linear weights, embedding tables).
inline tensor_entry tensor_weight(const char* name, int64_t rows, int64_t cols, weight* dst) {
    tensor_entry e;
    e.name = name;
    e.ndim = 2;
    e.shape[0] = rows;
    e.shape[1] = cols;
    e.types = TYPES_ALL;
    e.w = dst;
    return e;
}
// An f32 tensor of up to 4 dims (biases, norms, tables, buffers).
inline tensor_entry tensor_f32(const char* name, std::initializer_list<int64_t> shape, const float** dst) {
    tensor_entry e;
    e.name = name;
    int i = 0;
    for (int64_t s : shape)
        if (i < 4) e.shape[i++] = s;
    e.ndim = (int)shape.size();  // load_tensors rejects more than 4
    e.f = dst;
    return e;
}

// Checks and binds every entry of t[0, n) named prefix + entry.name; stops at
// the first problem with MULTIACT_ERR_MODEL and the mact reader's message.
multiact_status load_tensors(const mact_file& f, const std::string& prefix, const tensor_entry* t, size_t n,
                             multiact_error* err);
template <size_t N>
multiact_status load_tensors(const mact_file& f, const std::string& prefix, const tensor_entry (&t)[N],
                             multiact_error* err) {
    return load_tensors(f, prefix, t, N, err);
}

// One unsigned integer of metadata, required, in [lo, hi]; into *i32 or *i64.
struct meta_entry {
    const char* key = nullptr;
    uint32_t    lo = 1, hi = 1u << 24;
    int32_t*    i32 = nullptr;
    int64_t*    i64 = nullptr;
};
// "metadata '<prefix><key>' = v outside lo..hi" (or the reader's message when absent).
multiact_status load_meta(const mact_file& f, const std::string& prefix, const meta_entry* t, size_t n,
                          multiact_error* err);
template <size_t N>
multiact_status load_meta(const mact_file& f, const std::string& prefix, const meta_entry (&t)[N],
                          multiact_error* err) {
    return load_meta(f, prefix, t, N, err);
}

}  // namespace multiact
