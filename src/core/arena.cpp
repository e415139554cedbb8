// arena.cpp — the only heap allocation an arena makes is in arena_init.
#include "core/arena.h"

#include <cstdlib>
#include <new>

namespace multiact {

void* arena::alloc(size_t n, size_t align) {
    const uintptr_t b = reinterpret_cast<uintptr_t>(base);
    const uint64_t start = align_up((uint64_t)(b + used), align) - b;
    uint64_t end;
    if (!add_ok(start, n, &end) || end > cap) return nullptr;
    used = (size_t)end;
    if (used > peak) peak = used;
    return base + start;
}

multiact_status arena_init(arena* a, size_t cap, multiact_error* err) {
    *a = arena{};
    if (cap == 0) return MULTIACT_OK;
    const size_t rounded = (size_t)align_up(cap, 64);
    void* mem = std::aligned_alloc(64, rounded);
    if (!mem) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "cannot reserve an arena of %zu bytes", rounded);
    a->base = static_cast<uint8_t*>(mem);
    a->cap = rounded;
    a->owns = true;
    return MULTIACT_OK;
}

void arena_init_external(arena* a, void* mem, size_t cap) {
    *a = arena{};
    a->base = static_cast<uint8_t*>(mem);
    a->cap = cap;
}

void arena_free(arena* a) {
    if (a->owns) std::free(a->base);
    *a = arena{};
}

}  // namespace multiact
