#pragma once
// Bit-exact hashing for determinism tests: two runs are bit-identical iff their hashes agree (up to the
// 2^-64 collision odds of FNV-1a 64). Hashes the object representation, so -0.0 != +0.0 and NaN payloads
// count: exactly what "same bits" means.
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <Eigen/Core>

namespace retro::test {

class BitHash {
 public:
  void add_bytes(const void* data, std::size_t size) noexcept;
  template <typename T>
    requires std::is_trivially_copyable_v<T>
  void add(const T& value) noexcept {
    add_bytes(&value, sizeof(T));
  }
  // Dense Eigen objects, coefficient by coefficient in column-major order (layout-independent).
  template <typename Derived>
  void add(const Eigen::DenseBase<Derived>& m) noexcept {
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      for (Eigen::Index i = 0; i < m.rows(); ++i) {
        const typename Derived::Scalar v = m.derived().coeff(i, j);
        add(v);
      }
  }
  [[nodiscard]] std::uint64_t value() const noexcept { return state_; }

 private:
  std::uint64_t state_ = 0xcbf29ce484222325ull;  // FNV-1a 64 offset basis
};

[[nodiscard]] std::uint64_t hash_bytes(const void* data, std::size_t size) noexcept;

}  // namespace retro::test
