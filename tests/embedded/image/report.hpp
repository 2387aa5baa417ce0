#pragma once
// The test image's output format, shared by the bare-metal image and its host build.
//
// One line per value:  <key>[<index>] <type> <hex>
//   type d: a double, 16 hex digits of its IEEE-754 bits (bit-exact, no printf rounding)
//   type f: a float, 8 hex digits
//   type i: a status code or count, decimal
// Lines starting with '#' are information that differs by platform (stack high-water mark) and are not
// compared. No heap, no printf: the image formats into a fixed buffer and hands whole lines to a sink.
#include <bit>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

namespace retro::embedded {

class Report {
 public:
  using Sink = void (*)(const char* line);
  explicit Report(Sink sink) noexcept : sink_(sink) {}

  void value(const char* key, int index, double v) noexcept {
    begin(key, index);
    put(" d ");
    put_hex(std::bit_cast<std::uint64_t>(v), 16);
    finish();
  }
  void value(const char* key, int index, float v) noexcept {
    begin(key, index);
    put(" f ");
    put_hex(std::bit_cast<std::uint32_t>(v), 8);
    finish();
  }
  void integer(const char* key, long v) noexcept {
    begin(key, 0);
    put(" i ");
    if (v < 0) {
      put("-");
      v = -v;
    }
    char digits[24];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + static_cast<int>(v % 10));
      v /= 10;
    } while (v != 0 && n < 20);
    while (n > 0) put_char(digits[--n]);
    finish();
  }
  // Every coefficient of a fixed-size vector or matrix, column-major.
  template <typename Derived>
  void matrix(const char* key, const Eigen::MatrixBase<Derived>& m) noexcept {
    int index = 0;
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      for (Eigen::Index i = 0; i < m.rows(); ++i) value(key, index++, m.derived().coeff(i, j));
    }
  }
  void comment(const char* text) noexcept {
    length_ = 0;
    put("# ");
    put(text);
    finish(false);
  }
  void comment_integer(const char* key, long v) noexcept {
    length_ = 0;
    put("# ");
    put(key);
    put(" ");
    char digits[24];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + static_cast<int>(v % 10));
      v /= 10;
    } while (v > 0 && n < 20);
    while (n > 0) put_char(digits[--n]);
    finish(false);
  }
  // Data lines written so far (comments excluded).
  [[nodiscard]] long lines() const noexcept { return lines_; }

 private:
  void begin(const char* key, int index) noexcept {
    length_ = 0;
    put(key);
    put("[");
    char digits[12];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + index % 10);
      index /= 10;
    } while (index > 0 && n < 10);
    while (n > 0) put_char(digits[--n]);
    put("]");
  }
  void put_char(char c) noexcept {
    if (length_ + 2 < sizeof(buffer_)) buffer_[length_++] = c;
  }
  void put(const char* s) noexcept {
    for (std::size_t i = 0; s[i] != '\0' && i < sizeof(buffer_); ++i) put_char(s[i]);
  }
  void put_hex(std::uint64_t bits, int digits) noexcept {
    constexpr char kHex[] = "0123456789abcdef";
    for (int shift = 4 * (digits - 1); shift >= 0; shift -= 4) put_char(kHex[(bits >> shift) & 0xFu]);
  }
  void finish(bool data = true) noexcept {
    buffer_[length_++] = '\n';
    buffer_[length_] = '\0';
    sink_(buffer_);
    if (data) ++lines_;
  }

  Sink sink_;
  char buffer_[160] = {};
  std::size_t length_ = 0;
  long lines_ = 0;
};

}  // namespace retro::embedded
