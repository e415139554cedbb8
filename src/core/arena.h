// arena.h — fixed-size bump allocators. Sizes are computed before the first
// use; running out returns nullptr (callers turn it into MULTIACT_ERR_OUT_OF_MEMORY),
// never aborts. Nothing here touches the heap after arena_init.
#pragma once

#include "core/common.h"

namespace multiact {

struct arena {
    uint8_t* base = nullptr;
    size_t   cap  = 0;
    size_t   used = 0;
    size_t   peak = 0;
    bool     owns = false;
    bool     mapped = false;  // owned block from mmap (POSIX, cap >= ARENA_MMAP_MIN)

    // 64-byte aligned block of n bytes, or nullptr when the arena is exhausted.
    void* alloc(size_t n, size_t align = 64);
    template <class T> T* alloc_n(size_t count) {
        uint64_t bytes;
        if (!mul_ok(count, sizeof(T), &bytes)) return nullptr;
        return static_cast<T*>(alloc((size_t)bytes));
    }
    size_t mark() const { return used; }
    void   rewind(size_t m) { used = m; }
    void   reset() { used = 0; }
};

// For its lifetime, *dst works in the unused tail of *from (from the next 64-byte
// boundary of from->used, dst->cap bytes) when that tail is large enough; else dst
// is left as it is. Two arenas whose contents are never alive at the same time then
// touch one set of pages. The caller guarantees that: while dst holds anything, from
// allocates nothing, and from's allocations are rewound before dst is used again.
// On destruction dst is restored, with its peak raised to what the borrowed tail saw.
class arena_borrow {
public:
    arena_borrow(arena* dst, arena* from);
    ~arena_borrow();
    arena_borrow(const arena_borrow&) = delete;
    arena_borrow& operator=(const arena_borrow&) = delete;
    bool active() const { return on_; }

private:
    arena* dst_ = nullptr;
    arena* from_ = nullptr;
    arena saved_;
    size_t off_ = 0;
    bool on_ = false;
};

// Worst-case bytes of a list of blocks, each rounded up to 64 (for sizing).
struct arena_size {
    uint64_t bytes = 0;
    bool     overflow = false;
    void add(uint64_t n) {
        uint64_t r = align_up(n, 64);
        if (r < n || !add_ok(bytes, r, &bytes)) overflow = true;
    }
    template <class T> void add_n(uint64_t count) {
        uint64_t b;
        if (!mul_ok(count, sizeof(T), &b)) { overflow = true; return; }
        add(b);
    }
};

// Blocks of at least this many bytes are mapped pages on POSIX systems.
constexpr size_t ARENA_MMAP_MIN = (size_t)1 << 20;

// Reserves cap bytes (one aligned block) or adopts caller memory.
multiact_status arena_init(arena* a, size_t cap, multiact_error* err);
void      arena_init_external(arena* a, void* mem, size_t cap);
void      arena_free(arena* a);

}  // namespace multiact
