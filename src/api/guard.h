// guard.h — the one exception guard of the C API: every extern "C" entry point
// runs its body through guarded(), so no C++ exception crosses into C.
#pragma once

#include <exception>
#include <new>

#include "core/common.h"

namespace multiact {

// Runs f() (returning multiact_status); std::bad_alloc becomes
// MULTIACT_ERR_OUT_OF_MEMORY, anything else MULTIACT_ERR_INTERNAL, each with a
// message naming fn.
template <class F>
multiact_status guarded(multiact_error* err, const char* fn, F&& f) noexcept {
    try {
        return f();
    } catch (const std::bad_alloc&) {
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    } catch (const std::exception& e) {
        return fail(err, MULTIACT_ERR_INTERNAL, "%s: internal error: %s", fn, e.what());
    } catch (...) {
        return fail(err, MULTIACT_ERR_INTERNAL, "%s: internal error (unknown exception)", fn);
    }
}

// For creators: f(T** out) returns a status and on success stores the new
// object; on any failure (status or exception) the result is null.
template <class T, class F>
T* guarded_new(multiact_error* err, const char* fn, F&& f) noexcept {
    T* out = nullptr;
    const multiact_status st = guarded(err, fn, [&]() { return f(&out); });
    if (st != MULTIACT_OK) return nullptr;
    if (err) {
        err->status = MULTIACT_OK;
        err->message[0] = '\0';
    }
    return out;
}

// Reads a C enum field as the integer a C caller may have stored in it.
template <class E>
int32_t enum_value(const E& e) {
    static_assert(sizeof(E) == sizeof(int32_t), "multiact enums are 32-bit");
    int32_t v;
    std::memcpy(&v, &e, sizeof v);
    return v;
}

}  // namespace multiact
