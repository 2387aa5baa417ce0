#pragma once
// Helpers shared by the fuzz targets (docs/fuzzing.md): a bounds-checked reader over the fuzzer's bytes
// and an invariant check that aborts (a crash for libFuzzer, a failed test for the corpus replay), in
// every build type (assert() is compiled out in Release).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#define RETRO_FUZZ_CHECK(cond)                                                                  \
  do {                                                                                          \
    if (!(cond)) {                                                                              \
      std::fprintf(stderr, "%s:%d: fuzz invariant violated: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                             \
    }                                                                                           \
  } while (0)

namespace retro::fuzz {

// Reads the input front to back; past the end every read returns zeros (and empty() says so).
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) noexcept : p_(data), n_(size) {}
  [[nodiscard]] bool empty() const noexcept { return pos_ >= n_; }
  [[nodiscard]] std::size_t remaining() const noexcept { return pos_ < n_ ? n_ - pos_ : 0; }
  std::uint8_t u8() noexcept { return pos_ < n_ ? p_[pos_++] : 0; }
  std::uint16_t u16() noexcept {
    const std::uint16_t lo = u8();
    return static_cast<std::uint16_t>(lo | (u8() << 8));
  }
  std::uint32_t u32() noexcept {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(u8()) << (8 * i);
    return v;
  }
  std::uint64_t u64() noexcept {
    const std::uint64_t lo = u32();
    return lo | (static_cast<std::uint64_t>(u32()) << 32);
  }
  double f64() noexcept {
    const std::uint64_t bits = u64();
    double d = 0;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  // Copies up to n bytes into out (zero-filled past the end); returns how many came from the input.
  std::size_t bytes(std::uint8_t* out, std::size_t n) noexcept {
    std::size_t k = 0;
    for (; k < n && pos_ < n_; ++k) out[k] = p_[pos_++];
    for (std::size_t i = k; i < n; ++i) out[i] = 0;
    return k;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
};

}  // namespace retro::fuzz
