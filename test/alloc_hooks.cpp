// alloc_hooks.cpp — counts the heap allocations of the whole test binary, so
// tests can assert that a code path (e.g. the 50-step loop) never reaches the
// heap: heap_allocations() only grows.
//   * Normally: the global operator new/new[]/delete are replaced by versions
//     that count (malloc is not counted).
//   * Under ThreadSanitizer, and AddressSanitizer with clang: the sanitizer's
//     runtime defines those operators itself (a static library: the linker sees
//     two definitions), so the count comes from the sanitizer's malloc hook
//     instead, which sees operator new and malloc alike (stricter).
#include <doctest/doctest.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_THREAD__)
#define MULTIACT_TEST_SANITIZER_HOOK 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer) || __has_feature(address_sanitizer)
#define MULTIACT_TEST_SANITIZER_HOOK 1
#endif
#endif

namespace multiact_test {
static std::atomic<uint64_t> g_allocs{0};
uint64_t heap_allocations() { return g_allocs.load(std::memory_order_relaxed); }
}  // namespace multiact_test

#if MULTIACT_TEST_SANITIZER_HOOK
// <sanitizer/allocator_interface.h> (compiler-rt; GCC does not ship the header).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, size_t) { multiact_test::g_allocs.fetch_add(1, std::memory_order_relaxed); }
void on_free(const volatile void*) {}
// Installed while static objects are built, before main starts any thread.
const int g_hooks = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
#else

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
#endif  // MULTIACT_TEST_SANITIZER_HOOK

namespace {
void* volatile g_keep = nullptr;  // the allocation below cannot be elided
}

TEST_CASE("alloc hooks: heap_allocations counts an operator new") {
#if MULTIACT_TEST_SANITIZER_HOOK
    REQUIRE(g_hooks > 0);
#endif
    const uint64_t before = multiact_test::heap_allocations();
    g_keep = ::operator new(24);
    const uint64_t after = multiact_test::heap_allocations();
    ::operator delete(g_keep);
    g_keep = nullptr;
    CHECK(after == before + 1);
}
