// Heap-allocation counter. See allocation_counter.hpp for the design.
#include "retro_test/allocation_counter.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define RETRO_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RETRO_TEST_ASAN 1
#endif
#endif

namespace {
// Constant-initialised thread-local POD: safe to touch from inside malloc, before main, in any thread.
thread_local retro::test::AllocationTotals g_totals{};

inline void count_allocation(std::size_t bytes) noexcept {
  ++g_totals.allocations;
  g_totals.bytes += bytes;
}
inline void count_deallocation(const void* p) noexcept {
  if (p != nullptr) ++g_totals.deallocations;
}
}  // namespace

namespace retro::test {
AllocationTotals thread_allocation_totals() noexcept { return g_totals; }
}  // namespace retro::test

#if defined(RETRO_TEST_ASAN)
// ASan owns malloc; its hooks see every allocation (malloc, new, aligned variants).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void asan_malloc_hook(const volatile void*, std::size_t size) { count_allocation(size); }
void asan_free_hook(const volatile void* p) { count_deallocation(const_cast<const void*>(p)); }
const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(asan_malloc_hook, asan_free_hook);
}  // namespace
namespace retro::test {
bool allocation_counter_active() noexcept { return g_hooks_installed != 0; }
}  // namespace retro::test

#else
// Ordinary builds: interpose the C allocator and forward to glibc's internal entry points.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t size) {
  void* p = __libc_malloc(size);
  if (p != nullptr) count_allocation(size);
  return p;
}
void* calloc(std::size_t n, std::size_t size) {
  void* p = __libc_calloc(n, size);
  if (p != nullptr) count_allocation(n * size);
  return p;
}
void* realloc(void* old, std::size_t size) {
  void* p = __libc_realloc(old, size);
  if (p != nullptr) count_allocation(size);
  if (old != nullptr && (p != nullptr || size == 0)) count_deallocation(old);
  return p;
}
void free(void* p) {
  count_deallocation(p);
  __libc_free(p);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  void* p = __libc_memalign(alignment, size);
  if (p != nullptr) count_allocation(size);
  return p;
}
void* memalign(std::size_t alignment, std::size_t size) {
  void* p = __libc_memalign(alignment, size);
  if (p != nullptr) count_allocation(size);
  return p;
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  count_allocation(size);
  *out = p;
  return 0;
}
}  // extern "C"

// The global operator new/delete family goes through the interposed malloc/free, so each call is
// counted exactly once.
namespace {
void* new_impl(std::size_t size) {
  void* p = std::malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* new_aligned_impl(std::size_t size, std::align_val_t al) {
  const auto alignment = static_cast<std::size_t>(al);
  void* p = nullptr;
  if (posix_memalign(&p, alignment < sizeof(void*) ? sizeof(void*) : alignment, size == 0 ? 1 : size) != 0)
    throw std::bad_alloc();
  return p;
}
}  // namespace
void* operator new(std::size_t size) { return new_impl(size); }
void* operator new[](std::size_t size) { return new_impl(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return std::malloc(size == 0 ? 1 : size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return std::malloc(size == 0 ? 1 : size); }
void* operator new(std::size_t size, std::align_val_t al) { return new_aligned_impl(size, al); }
void* operator new[](std::size_t size, std::align_val_t al) { return new_aligned_impl(size, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace retro::test {
bool allocation_counter_active() noexcept {
  // Probe: one malloc must move the counter, or the interposition did not take.
  const auto before = g_totals.allocations;
  void* volatile p = std::malloc(16);
  const bool moved = g_totals.allocations != before;
  std::free(p);
  return moved;
}
}  // namespace retro::test
#endif
