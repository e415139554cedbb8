// alloc_hooks.cpp — replaces the global operator new/new[]/delete of the whole
// test binary with versions that count allocations, so tests can assert that
// a code path (e.g. the 50-step loop) never reaches the heap through them.
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace multiact_test {
static std::atomic<uint64_t> g_allocs{0};
uint64_t heap_allocations() { return g_allocs.load(std::memory_order_relaxed); }
}  // namespace multiact_test

namespace {
void* counted(std::size_t n) {
    multiact_test::g_allocs.fetch_add(1, std::memory_order_relaxed);
    return std::malloc(n ? n : 1);
}
void* counted_aligned(std::size_t n, std::size_t a) {
    multiact_test::g_allocs.fetch_add(1, std::memory_order_relaxed);
    if (a < sizeof(void*)) a = sizeof(void*);
    const std::size_t r = (n + a - 1) / a * a;
    return std::aligned_alloc(a, r ? r : a);
}
}  // namespace

void* operator new(std::size_t n) {
    void* p = counted(n);
    if (!p) throw std::bad_alloc();
    return p;
}
void* operator new[](std::size_t n) {
    void* p = counted(n);
    if (!p) throw std::bad_alloc();
    return p;
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted(n); }
void* operator new(std::size_t n, std::align_val_t a) {
    void* p = counted_aligned(n, (std::size_t)a);
    if (!p) throw std::bad_alloc();
    return p;
}
void* operator new[](std::size_t n, std::align_val_t a) {
    void* p = counted_aligned(n, (std::size_t)a);
    if (!p) throw std::bad_alloc();
    return p;
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
    return counted_aligned(n, (std::size_t)a);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
    return counted_aligned(n, (std::size_t)a);
}

void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
