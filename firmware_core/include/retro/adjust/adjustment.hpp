#pragma once
// The output of one RETRO adjustment (paper form or sensitivity form): the control change delta_u and
// the first-order state change delta_x it causes through the linearised dynamics.
//   u*_t = u_bar_t + delta_u_t,   x*_t = x_bar_t + delta_x_t   (delta_x_0 = 0).
// On failure both are all zero, so applying a failed adjustment is the nominal plan unchanged.
#include <array>
#include <cstddef>
#include <cstdint>

#include <Eigen/Cholesky>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/extent.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::adjust {

enum class AdjustForm : std::uint8_t { paper = 0, sensitivity = 1 };

template <typename Scalar, int NX, int NU, int T>
struct Adjustment {
  AdjustStatus status = AdjustStatus::ok;
  AdjustForm form = AdjustForm::paper;
  std::array<Vec<Scalar, NU>, detail::extent<T>> delta_u{};
  std::array<Vec<Scalar, NX>, detail::extent<T + 1>> delta_x{};
  std::uint32_t plan_revision = 0;  // Nominal::plan_revision the adjustment was computed on

  void set_zero() noexcept {
    for (auto& v : delta_u) v.setZero();
    for (auto& v : delta_x) v.setZero();
  }
  // The start of every adjustment: all zero, of form `f`, computed on the nominal's `revision`.
  void begin(AdjustForm f, std::uint32_t revision) noexcept {
    set_zero();
    form = f;
    plan_revision = revision;
  }
  // A failed adjustment: all zero (applying it leaves the nominal plan unchanged) with status `st`.
  AdjustStatus fail(AdjustStatus st) noexcept {
    set_zero();
    status = st;
    return st;
  }
};

namespace detail {

// delta_x_{t+1} = f_x delta_x_t + f_u delta_u_t, delta_x_0 = 0 (O(T (NX^2 + NX NU))).
template <typename Scalar, int NX, int NU, int T, typename NominalT>
inline void forward_sweep(const NominalT& n, Adjustment<Scalar, NX, NU, T>& a) noexcept {
  a.delta_x[0].setZero();
  for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t) {
    a.delta_x[t + 1].noalias() = n.f_x[t] * a.delta_x[t];
    a.delta_x[t + 1].noalias() += n.f_u[t] * a.delta_u[t];
  }
}

// Solves (D M D + I - D) x = D b with D = diag(free) (free_i in {0, 1}): the control law restricted to the
// controls that are not clamped at a box limit; clamped entries of x are zero. False when the restricted
// M is not positive definite.
template <typename Scalar, int NU>
[[nodiscard]] inline bool factor_masked(const Mat<Scalar, NU, NU>& m, const Vec<Scalar, NU>& free,
                                        Eigen::LLT<Mat<Scalar, NU, NU>>& llt) noexcept {
  Mat<Scalar, NU, NU> mm;
  for (int j = 0; j < NU; ++j)
    for (int i = 0; i < NU; ++i) {
      const bool on = free(i) != Scalar(0) && free(j) != Scalar(0);
      mm(i, j) = on ? m(i, j) : (i == j ? Scalar(1) : Scalar(0));
    }
  llt.compute(mm);
  if (llt.info() != Eigen::Success) return false;
  const Mat<Scalar, NU, NU> l = llt.matrixL();
  for (int i = 0; i < NU; ++i)
    if (!(l(i, i) > Scalar(0)) || !is_finite(l(i, i))) return false;
  return true;
}

template <typename Scalar, int NU>
inline void solve_masked(const Eigen::LLT<Mat<Scalar, NU, NU>>& llt, const Vec<Scalar, NU>& free,
                         const Vec<Scalar, NU>& b, Vec<Scalar, NU>& x) noexcept {
  Vec<Scalar, NU> bm;
  for (int i = 0; i < NU; ++i) bm(i) = free(i) != Scalar(0) ? b(i) : Scalar(0);
  x = llt.solve(bm);
  for (int i = 0; i < NU; ++i)
    if (free(i) == Scalar(0)) x(i) = Scalar(0);
}

}  // namespace detail

}  // namespace retro::adjust
