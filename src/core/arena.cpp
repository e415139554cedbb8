// arena.cpp — the only allocation an arena makes is in arena_init.
#include "core/arena.h"

#include <cstdlib>
#include <new>

// Not under AddressSanitizer: a heap block keeps its redzone past the end.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MULTIACT_ARENA_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define MULTIACT_ARENA_ASAN 1
#endif
#if (defined(__unix__) || defined(__APPLE__)) && !defined(MULTIACT_ARENA_ASAN)
#include <sys/mman.h>
#define MULTIACT_ARENA_MMAP 1
#endif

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
    void* mem = nullptr;
#ifdef MULTIACT_ARENA_MMAP
    // Large blocks are mapped directly, so freeing one returns it to the system:
    // through malloc, glibc raises its mmap threshold after the first large free
    // and later arenas come from the brk heap, which keeps freed pages
    // (docs/distribution.md §3). Pages are 64-byte aligned.
    if (rounded >= ARENA_MMAP_MIN) {
        mem = mmap(nullptr, rounded, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (mem == MAP_FAILED) mem = nullptr;
        a->mapped = mem != nullptr;
    }
#endif
    if (!mem) mem = std::aligned_alloc(64, rounded);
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
#ifdef MULTIACT_ARENA_MMAP
    if (a->owns && a->mapped) {
        munmap(a->base, a->cap);
        *a = arena{};
        return;
    }
#endif
    if (a->owns) std::free(a->base);
    *a = arena{};
}

arena_borrow::arena_borrow(arena* dst, arena* from) : dst_(dst), from_(from) {
    if (!dst || !from || !from->base || !dst->base) return;
    const size_t off = (size_t)align_up(from->used, 64);
    if (off > from->cap || from->cap - off < dst->cap) return;
    saved_ = *dst;
    off_ = off;
    arena v;
    v.base = from->base + off;
    v.cap = dst->cap;
    *dst = v;
    on_ = true;
}

arena_borrow::~arena_borrow() {
    if (!on_) return;
    const size_t pk = dst_->peak;
    *dst_ = saved_;
    if (pk > dst_->peak) dst_->peak = pk;
    if (off_ + pk > from_->peak) from_->peak = off_ + pk;
}

}  // namespace multiact
