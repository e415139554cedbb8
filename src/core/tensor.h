// tensor.h — a small strided view of up to 4 dims over caller memory.
// shape[0] is outermost (PyTorch order); strides count elements, may be any
// non-negative value (0 = broadcast along that dim). Views never own or
// allocate: slice/select/permute/reshape return new views of the same data,
// copies and reductions write into tensors the caller allocated. Element
// arithmetic is f32; typ tags the storage and the functions reject other types.
#pragma once

#include <initializer_list>

#include "core/common.h"

namespace multiact {

constexpr int TENSOR_MAX_DIMS = 4;

struct tensor {
    type    typ  = TYPE_F32;
    int     ndim = 0;                       // 0 = a scalar (one element)
    int64_t shape[TENSOR_MAX_DIMS]  = {};
    int64_t stride[TENSOR_MAX_DIMS] = {};   // in elements
    float*  data = nullptr;

    int64_t numel() const {
        int64_t n = 1;
        for (int d = 0; d < ndim; d++) n *= shape[d];
        return n;
    }
    bool is_contiguous() const;  // row-major with no gaps (size-1 dims ignored)
    // Address of an element by index (no bounds check; use in inner loops).
    float* ptr(int64_t i0 = 0, int64_t i1 = 0, int64_t i2 = 0, int64_t i3 = 0) const {
        return data + i0 * stride[0] + i1 * stride[1] + i2 * stride[2] + i3 * stride[3];
    }
};

// A contiguous f32 view of data with the given shape (ndim 0..4).
// Returns MULTIACT_ERR_INVALID_ARG for a bad ndim or a negative size.
multiact_status tensor_make(float* data, int ndim, const int64_t* shape, tensor* out, multiact_error* err);
// Convenience for literals: tensor_of(p, {2, 3}); an invalid shape gives ndim = -1.
tensor tensor_of(float* data, std::initializer_list<int64_t> shape);

bool tensor_same_shape(const tensor& a, const tensor& b);

// Views. dim may be negative (counts from the end).
// Elements start, start+step, ... < end along dim (0 <= start <= end <= size, step >= 1).
multiact_status tensor_slice(const tensor& t, int dim, int64_t start, int64_t end, int64_t step, tensor* out,
                       multiact_error* err);
// Index `index` along dim, dropping that dim.
multiact_status tensor_select(const tensor& t, int dim, int64_t index, tensor* out, multiact_error* err);
// out.shape[i] = t.shape[perm[i]]; perm is a permutation of 0..ndim-1.
multiact_status tensor_permute(const tensor& t, const int* perm, tensor* out, multiact_error* err);
multiact_status tensor_transpose(const tensor& t, int d0, int d1, tensor* out, multiact_error* err);
// New shape over the same elements; t must be contiguous. One size may be -1 (inferred).
multiact_status tensor_reshape(const tensor& t, int ndim, const int64_t* shape, tensor* out, multiact_error* err);

// Copies. dst must have src's shape; any strides on both sides (no overlap).
multiact_status tensor_copy(const tensor& src, const tensor& dst, multiact_error* err);
// Gathers t into buf (cap floats) as a contiguous tensor *out.
multiact_status tensor_contiguous(const tensor& t, float* buf, int64_t cap, tensor* out, multiact_error* err);
// dst = parts[0] ++ parts[1] ++ ... along dim; all other sizes must match dst.
multiact_status tensor_concat(const tensor* parts, int n_parts, int dim, const tensor& dst, multiact_error* err);

// Reductions over the last dim, summed in index order. dst has t's shape
// without the last dim (or with it as size 1). max of an empty row is -inf.
multiact_status tensor_sum_last(const tensor& t, const tensor& dst, multiact_error* err);
multiact_status tensor_mean_last(const tensor& t, const tensor& dst, multiact_error* err);
multiact_status tensor_max_last(const tensor& t, const tensor& dst, multiact_error* err);

}  // namespace multiact
