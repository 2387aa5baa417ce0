#pragma once
// Finite-value checks. Every public entry point of firmware_core that accepts numbers from outside
// (sensors, configuration, the HAL) rejects NaN and infinity with a status before touching its state.
#include <cmath>

#include <Eigen/Core>

namespace retro {

template <typename Derived>
[[nodiscard]] inline bool all_finite(const Eigen::DenseBase<Derived>& m) noexcept {
  // Written as an explicit loop (not m.allFinite()) so the check is obvious and works for any scalar
  // that provides std::isfinite, including the dual numbers used in the derivative tests.
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      using std::isfinite;
      if (!isfinite(m.derived().coeff(i, j))) return false;
    }
  }
  return true;
}

template <typename Scalar>
[[nodiscard]] inline bool is_finite(Scalar x) noexcept {
  using std::isfinite;
  return isfinite(x);
}

}  // namespace retro
