#pragma once
// Counting heap allocations, to prove that a hot path does not allocate.
//
// How it works: in ordinary builds, allocation_counter.cpp defines malloc, calloc, realloc, free,
// aligned_alloc, posix_memalign and the global operator new/delete family; each forwards to glibc's
// __libc_* entry points and bumps a per-thread counter. In AddressSanitizer builds (where ASan owns
// malloc) it installs ASan's malloc/free hooks instead, which see every allocation, including those of
// operator new. Either way the count covers C and C++ allocations made by the calling thread.
//
// Use it on your own loop the same way (docs/testing.md):
//   retro::test::AllocationScope scope;
//   my_hot_path();
//   EXPECT_EQ(scope.allocations(), 0u);
// or  RETRO_EXPECT_NO_ALLOCATION(my_hot_path());
#include <cstddef>
#include <cstdint>

namespace retro::test {

struct AllocationTotals {
  std::uint64_t allocations = 0;    // successful malloc/calloc/realloc/new calls
  std::uint64_t deallocations = 0;  // free/delete calls with a non-null pointer
  std::uint64_t bytes = 0;          // bytes requested by those allocations
};

// Running totals for the calling thread since it started.
[[nodiscard]] AllocationTotals thread_allocation_totals() noexcept;

// True when the interposition or the sanitizer hooks are active in this executable. A test that relies
// on the counter asserts this first, so a broken counter can never make a test pass silently.
[[nodiscard]] bool allocation_counter_active() noexcept;

// Counts what the calling thread allocates between construction and the query.
class AllocationScope {
 public:
  AllocationScope() noexcept : start_(thread_allocation_totals()) {}
  [[nodiscard]] std::uint64_t allocations() const noexcept {
    return thread_allocation_totals().allocations - start_.allocations;
  }
  [[nodiscard]] std::uint64_t deallocations() const noexcept {
    return thread_allocation_totals().deallocations - start_.deallocations;
  }
  [[nodiscard]] std::uint64_t bytes() const noexcept { return thread_allocation_totals().bytes - start_.bytes; }

 private:
  AllocationTotals start_;
};

}  // namespace retro::test

// GoogleTest helper. The statement (commas allowed) runs exactly once.
#define RETRO_EXPECT_NO_ALLOCATION(...)                                              \
  do {                                                                               \
    ASSERT_TRUE(::retro::test::allocation_counter_active());                         \
    ::retro::test::AllocationScope retro_alloc_scope_;                               \
    __VA_ARGS__;                                                                     \
    const auto retro_allocs_ = retro_alloc_scope_.allocations();                     \
    const auto retro_frees_ = retro_alloc_scope_.deallocations();                    \
    EXPECT_EQ(retro_allocs_, 0u) << "heap allocations inside: " #__VA_ARGS__;        \
    EXPECT_EQ(retro_frees_, 0u) << "heap deallocations inside: " #__VA_ARGS__;       \
  } while (0)
