// tensor_table.cpp — the one routine behind every loader's tensor table.
#include "io/tensor_table.h"

namespace multiact {

namespace {

multiact_status expect_shape(const mact_file& f, const char* name, const tensor_entry& e, const mact_tensor** t,
                             multiact_error* err) {
    const int64_t* s = e.shape;
    switch (e.ndim) {
        case 1: return f.expect(name, {s[0]}, e.types, t, err);
        case 2: return f.expect(name, {s[0], s[1]}, e.types, t, err);
        case 3: return f.expect(name, {s[0], s[1], s[2]}, e.types, t, err);
        case 4: return f.expect(name, {s[0], s[1], s[2], s[3]}, e.types, t, err);
        default: break;
    }
    return fail(err, MULTIACT_ERR_MODEL, "tensor '%s': the loader asks for %d dimensions (1..4)", name, e.ndim);
}

}  // namespace

multiact_status load_tensors(const mact_file& f, const std::string& prefix, const tensor_entry* t, size_t n,
                             multiact_error* err) {
    std::string name;
    for (size_t i = 0; i < n; i++) {
        const tensor_entry& e = t[i];
        name = prefix + e.name;
        if ((e.w && e.ndim != 2) || (e.f && e.types != TYPES_F32) || !e.w == !e.f)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "tensor table entry '%s' is malformed", name.c_str());
        const mact_tensor* mt = nullptr;
        const multiact_status st = expect_shape(f, name.c_str(), e, &mt, err);
        if (st != MULTIACT_OK) return st;
        if (e.w) {
            e.w->typ = mt->typ;
            e.w->rows = e.shape[0];
            e.w->cols = e.shape[1];
            e.w->data = mt->data;
        } else {
            *e.f = static_cast<const float*>(mt->data);
        }
    }
    return MULTIACT_OK;
}

multiact_status load_meta(const mact_file& f, const std::string& prefix, const meta_entry* t, size_t n,
                          multiact_error* err) {
    std::string key;
    for (size_t i = 0; i < n; i++) {
        const meta_entry& e = t[i];
        key = prefix + e.key;
        uint32_t v = 0;
        const multiact_status st = f.get_u32(key.c_str(), &v, err);
        if (st != MULTIACT_OK) return st;
        if (v < e.lo || v > e.hi)
            return fail(err, MULTIACT_ERR_MODEL, "metadata '%s' = %u outside %u..%u", key.c_str(), v, e.lo, e.hi);
        if (e.i32) *e.i32 = (int32_t)v;
        if (e.i64) *e.i64 = (int64_t)v;
    }
    return MULTIACT_OK;
}

}  // namespace multiact
