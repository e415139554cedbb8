// tensor.cpp — strided views, copies, concat and last-dim reductions.
#include "core/tensor.h"

#include <limits>

namespace multiact {

namespace {

// The dims of t padded at the front with size-1 dims to exactly 4.
struct dims4 {
    int64_t n[4];
    int64_t s[4];
};
dims4 pad4(const tensor& t) {
    dims4 d;
    const int lead = TENSOR_MAX_DIMS - t.ndim;
    for (int i = 0; i < TENSOR_MAX_DIMS; i++) {
        d.n[i] = i < lead ? 1 : t.shape[i - lead];
        d.s[i] = i < lead ? 0 : t.stride[i - lead];
    }
    return d;
}

multiact_status check(const tensor& t, const char* what, multiact_error* err) {
    if (t.ndim < 0 || t.ndim > TENSOR_MAX_DIMS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor %s: %d dims (0..%d supported)", what, t.ndim, TENSOR_MAX_DIMS);
    if (t.typ != TYPE_F32)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor %s: type %s, only f32 is supported here", what,
                    type_name(t.typ));
    for (int d = 0; d < t.ndim; d++)
        if (t.shape[d] < 0 || t.stride[d] < 0)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor %s: negative size or stride in dim %d", what, d);
    if (!t.data && t.numel() > 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor %s: null data", what);
    return MULTIACT_OK;
}

multiact_status norm_dim(const tensor& t, int* dim, const char* op, multiact_error* err) {
    const int d = *dim < 0 ? *dim + t.ndim : *dim;
    if (d < 0 || d >= t.ndim)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: dim %d out of range for %d dims", op, *dim, t.ndim);
    *dim = d;
    return MULTIACT_OK;
}

}  // namespace

bool tensor::is_contiguous() const {
    int64_t expect = 1;
    for (int d = ndim - 1; d >= 0; d--) {
        if (shape[d] == 0) return true;
        if (shape[d] == 1) continue;
        if (stride[d] != expect) return false;
        expect *= shape[d];
    }
    return true;
}

multiact_status tensor_make(float* data, int ndim, const int64_t* shape, tensor* out, multiact_error* err) {
    if (ndim < 0 || ndim > TENSOR_MAX_DIMS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_make: %d dims (0..%d supported)", ndim, TENSOR_MAX_DIMS);
    tensor t;
    t.ndim = ndim;
    t.data = data;
    int64_t st = 1;
    for (int d = ndim - 1; d >= 0; d--) {
        if (shape[d] < 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_make: size %lld in dim %d", (long long)shape[d], d);
        t.shape[d] = shape[d];
        t.stride[d] = st;
        uint64_t next;
        if (!mul_ok((uint64_t)st, (uint64_t)(shape[d] ? shape[d] : 1), &next) || next > (uint64_t)INT64_MAX)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_make: element count overflows");
        st = (int64_t)next;
    }
    *out = t;
    return MULTIACT_OK;
}

tensor tensor_of(float* data, std::initializer_list<int64_t> shape) {
    tensor t;
    int64_t s[TENSOR_MAX_DIMS] = {};
    if (shape.size() > (size_t)TENSOR_MAX_DIMS) { t.ndim = -1; return t; }
    int i = 0;
    for (int64_t v : shape) s[i++] = v;
    if (tensor_make(data, i, s, &t, nullptr) != MULTIACT_OK) t.ndim = -1;
    return t;
}

bool tensor_same_shape(const tensor& a, const tensor& b) {
    if (a.ndim != b.ndim) return false;
    for (int d = 0; d < a.ndim; d++)
        if (a.shape[d] != b.shape[d]) return false;
    return true;
}

multiact_status tensor_slice(const tensor& t, int dim, int64_t start, int64_t end, int64_t step, tensor* out,
                       multiact_error* err) {
    if (multiact_status st = check(t, "slice input", err)) return st;
    if (multiact_status st = norm_dim(t, &dim, "tensor_slice", err)) return st;
    if (step < 1 || start < 0 || end < start || end > t.shape[dim])
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_slice: [%lld:%lld:%lld] invalid for size %lld in dim %d",
                    (long long)start, (long long)end, (long long)step, (long long)t.shape[dim], dim);
    tensor r = t;
    r.shape[dim] = (end - start + step - 1) / step;
    r.stride[dim] = t.stride[dim] * step;
    r.data = r.shape[dim] ? t.data + start * t.stride[dim] : t.data;
    *out = r;
    return MULTIACT_OK;
}

multiact_status tensor_select(const tensor& t, int dim, int64_t index, tensor* out, multiact_error* err) {
    if (multiact_status st = check(t, "select input", err)) return st;
    if (multiact_status st = norm_dim(t, &dim, "tensor_select", err)) return st;
    if (index < 0 || index >= t.shape[dim])
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_select: index %lld out of range for size %lld in dim %d",
                    (long long)index, (long long)t.shape[dim], dim);
    tensor r;
    r.typ = t.typ;
    r.data = t.data + index * t.stride[dim];
    for (int d = 0, o = 0; d < t.ndim; d++) {
        if (d == dim) continue;
        r.shape[o] = t.shape[d];
        r.stride[o] = t.stride[d];
        o++;
    }
    r.ndim = t.ndim - 1;
    *out = r;
    return MULTIACT_OK;
}

multiact_status tensor_permute(const tensor& t, const int* perm, tensor* out, multiact_error* err) {
    if (multiact_status st = check(t, "permute input", err)) return st;
    bool seen[TENSOR_MAX_DIMS] = {};
    tensor r = t;
    for (int d = 0; d < t.ndim; d++) {
        const int p = perm[d];
        if (p < 0 || p >= t.ndim || seen[p])
            return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_permute: entry %d (%d) is not a permutation of %d dims", d,
                        p, t.ndim);
        seen[p] = true;
        r.shape[d] = t.shape[p];
        r.stride[d] = t.stride[p];
    }
    *out = r;
    return MULTIACT_OK;
}

multiact_status tensor_transpose(const tensor& t, int d0, int d1, tensor* out, multiact_error* err) {
    if (multiact_status st = check(t, "transpose input", err)) return st;
    if (multiact_status st = norm_dim(t, &d0, "tensor_transpose", err)) return st;
    if (multiact_status st = norm_dim(t, &d1, "tensor_transpose", err)) return st;
    int perm[TENSOR_MAX_DIMS] = {0, 1, 2, 3};
    perm[d0] = d1;
    perm[d1] = d0;
    return tensor_permute(t, perm, out, err);
}

multiact_status tensor_reshape(const tensor& t, int ndim, const int64_t* shape, tensor* out, multiact_error* err) {
    if (multiact_status st = check(t, "reshape input", err)) return st;
    if (!t.is_contiguous()) return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_reshape: input is not contiguous");
    if (ndim < 0 || ndim > TENSOR_MAX_DIMS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_reshape: %d dims (0..%d supported)", ndim, TENSOR_MAX_DIMS);
    int64_t s[TENSOR_MAX_DIMS] = {};
    int infer = -1;
    int64_t known = 1;
    for (int d = 0; d < ndim; d++) {
        s[d] = shape[d];
        if (s[d] == -1 && infer < 0) { infer = d; continue; }
        if (s[d] < 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_reshape: size %lld in dim %d", (long long)s[d], d);
        known *= s[d];
    }
    const int64_t n = t.numel();
    if (infer >= 0) {
        if (known == 0 || n % known != 0)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_reshape: cannot infer dim %d for %lld elements", infer,
                        (long long)n);
        s[infer] = n / known;
        known = n;
    }
    if (known != n)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_reshape: %lld elements cannot take a shape of %lld",
                    (long long)n, (long long)known);
    return tensor_make(t.data, ndim, s, out, err);
}

multiact_status tensor_copy(const tensor& src, const tensor& dst, multiact_error* err) {
    if (multiact_status st = check(src, "copy source", err)) return st;
    if (multiact_status st = check(dst, "copy destination", err)) return st;
    if (!tensor_same_shape(src, dst)) return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_copy: shapes differ");
    const dims4 a = pad4(src), b = pad4(dst);
    for (int64_t i = 0; i < a.n[0]; i++)
        for (int64_t j = 0; j < a.n[1]; j++)
            for (int64_t k = 0; k < a.n[2]; k++) {
                const float* s = src.data + i * a.s[0] + j * a.s[1] + k * a.s[2];
                float* d = dst.data + i * b.s[0] + j * b.s[1] + k * b.s[2];
                if (a.s[3] == 1 && b.s[3] == 1) {
                    std::memcpy(d, s, sizeof(float) * (size_t)a.n[3]);
                } else {
                    for (int64_t l = 0; l < a.n[3]; l++) d[l * b.s[3]] = s[l * a.s[3]];
                }
            }
    return MULTIACT_OK;
}

multiact_status tensor_contiguous(const tensor& t, float* buf, int64_t cap, tensor* out, multiact_error* err) {
    if (multiact_status st = check(t, "contiguous input", err)) return st;
    if (t.numel() > cap)
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "tensor_contiguous: %lld elements, buffer holds %lld",
                    (long long)t.numel(), (long long)cap);
    tensor r;
    if (multiact_status st = tensor_make(buf, t.ndim, t.shape, &r, err)) return st;
    if (multiact_status st = tensor_copy(t, r, err)) return st;
    *out = r;
    return MULTIACT_OK;
}

multiact_status tensor_concat(const tensor* parts, int n_parts, int dim, const tensor& dst, multiact_error* err) {
    if (multiact_status st = check(dst, "concat destination", err)) return st;
    if (multiact_status st = norm_dim(dst, &dim, "tensor_concat", err)) return st;
    int64_t total = 0;
    for (int p = 0; p < n_parts; p++) {
        const tensor& t = parts[p];
        if (multiact_status st = check(t, "concat part", err)) return st;
        if (t.ndim != dst.ndim)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_concat: part %d has %d dims, destination %d", p, t.ndim,
                        dst.ndim);
        for (int d = 0; d < dst.ndim; d++)
            if (d != dim && t.shape[d] != dst.shape[d])
                return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_concat: part %d size %lld in dim %d, destination %lld",
                            p, (long long)t.shape[d], d, (long long)dst.shape[d]);
        total += t.shape[dim];
    }
    if (total != dst.shape[dim])
        return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor_concat: parts sum to %lld along dim %d, destination has %lld",
                    (long long)total, dim, (long long)dst.shape[dim]);
    int64_t off = 0;
    for (int p = 0; p < n_parts; p++) {
        tensor view;
        const int64_t len = parts[p].shape[dim];
        if (multiact_status st = tensor_slice(dst, dim, off, off + len, 1, &view, err)) return st;
        if (multiact_status st = tensor_copy(parts[p], view, err)) return st;
        off += len;
    }
    return MULTIACT_OK;
}

namespace {

enum class red { sum, mean, max };

multiact_status reduce_last(const tensor& t, const tensor& dst, red kind, multiact_error* err) {
    if (multiact_status st = check(t, "reduction input", err)) return st;
    if (multiact_status st = check(dst, "reduction output", err)) return st;
    if (t.ndim < 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "reduction: input has no dims");
    tensor d = dst;
    if (dst.ndim == t.ndim && dst.shape[t.ndim - 1] == 1) d.ndim = t.ndim - 1;  // keepdim form
    bool ok = d.ndim == t.ndim - 1;
    for (int i = 0; ok && i < d.ndim; i++) ok = d.shape[i] == t.shape[i];
    if (!ok) return fail(err, MULTIACT_ERR_INVALID_ARG, "reduction: output shape must be the input's without the last dim");
    if (kind == red::mean && t.shape[t.ndim - 1] == 0)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "reduction: mean over an empty dim");
    const dims4 a = pad4(t);
    tensor d4 = d;  // leading dims of d, padded to 3
    const int lead = 3 - d.ndim;
    int64_t ds[3];
    for (int i = 0; i < 3; i++) ds[i] = i < lead ? 0 : d4.stride[i - lead];
    const int64_t n = a.n[3];
    for (int64_t i = 0; i < a.n[0]; i++)
        for (int64_t j = 0; j < a.n[1]; j++)
            for (int64_t k = 0; k < a.n[2]; k++) {
                const float* s = t.data + i * a.s[0] + j * a.s[1] + k * a.s[2];
                float acc = kind == red::max ? -std::numeric_limits<float>::infinity() : 0.0f;
                for (int64_t l = 0; l < n; l++) {
                    const float v = s[l * a.s[3]];
                    if (kind == red::max) acc = v > acc ? v : acc;
                    else acc += v;
                }
                if (kind == red::mean) acc /= (float)n;
                dst.data[i * ds[0] + j * ds[1] + k * ds[2]] = acc;
            }
    return MULTIACT_OK;
}

}  // namespace

multiact_status tensor_sum_last(const tensor& t, const tensor& dst, multiact_error* err) { return reduce_last(t, dst, red::sum, err); }
multiact_status tensor_mean_last(const tensor& t, const tensor& dst, multiact_error* err) {
    return reduce_last(t, dst, red::mean, err);
}
multiact_status tensor_max_last(const tensor& t, const tensor& dst, multiact_error* err) { return reduce_last(t, dst, red::max, err); }

}  // namespace multiact
