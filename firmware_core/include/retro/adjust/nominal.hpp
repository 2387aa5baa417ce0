#pragma once
// The nominal trajectory plus its linearisation: everything the RETRO adjustment needs from a DDP
// solution, as plain fixed-size arrays (so the adjustment does not depend on the solver's types).
//
// Index convention (docs/retro_math.md, section 1): knots t = 0..T, controls t = 0..T-1,
//   x_{t+1} = f(x_t, u_t),   f_x[t] = df/dx,  f_u[t] = df/du at (x_bar[t], u_bar[t]).
// The target enters the cost only through one quadratic term per knot,
//   L_target(x_t; o_t) = 1/2 (h_t(x_t) - o_t)^T W_t (h_t(x_t) - o_t),
// with the task point p_t = h_t(x_bar[t]) (usually the TCP position, m), its Jacobian H_t = dh_t/dx
// (3 x NX) and the weight W_t (3 x 3, symmetric PSD; zero at knots with no target term).
// R_t = l_uu[t] is the running cost's control Hessian (the paper's R_t).
// The DDP terms (K, Q_uu) are those of the last backward pass at the nominal; k is not used.
//
// Memory: sizeof(Nominal<double,14,7,100>) is about 0.33 MB; keep it static or inside a controller.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/adjust/extent.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::adjust {

template <typename Scalar, int NX, int NU, int T>
struct Nominal {
  static_assert(is_fixed_dimension<NX> && is_fixed_dimension<NU>, "state/control sizes must be fixed");
  static_assert(T >= 1, "horizon must have at least one step");
  static constexpr int kStates = NX;
  static constexpr int kControls = NU;
  static constexpr int kHorizon = T;
  using StateVec = Vec<Scalar, NX>;
  using ControlVec = Vec<Scalar, NU>;

  std::array<StateVec, detail::extent<T + 1>> x_bar{};                 // nominal states (units of the problem)
  std::array<ControlVec, detail::extent<T>> u_bar{};                   // nominal controls
  std::array<Mat<Scalar, NX, NX>, detail::extent<T>> f_x{};            // dynamics Jacobians
  std::array<Mat<Scalar, NX, NU>, detail::extent<T>> f_u{};            // the discrete B_t
  std::array<Mat<Scalar, NU, NX>, detail::extent<T>> K{};              // DDP feedback gains
  std::array<Mat<Scalar, NU, NU>, detail::extent<T>> Q_uu{};           // DDP Q_uu (with second-order terms if DDP)
  std::array<Mat<Scalar, NU, NU>, detail::extent<T>> l_uu{};           // R_t, running-cost control Hessian
  std::array<ControlVec, detail::extent<T>> u_free{};                  // 1 = control free, 0 = clamped at a box limit
  std::array<Vec3<Scalar>, detail::extent<T + 1>> task_point{};        // p_t = h_t(x_bar[t]), m
  std::array<Mat<Scalar, 3, NX>, detail::extent<T + 1>> task_jacobian{};  // H_t
  std::array<Mat3<Scalar>, detail::extent<T + 1>> target_weight{};     // W_t, 1/m^2 (cost units per m^2)
  Scalar t0_s = Scalar(0);                             // time of knot 0, s
  Scalar dt_s = Scalar(0);                             // knot spacing, s
  // Bumped by whoever changes the linearisation (f_x, f_u, K, Q_uu, l_uu, u_free): the DDP adapter, retime().
  // A SensitivityCache remembers the value it was prepared for.
  std::uint32_t linearisation_revision = 0;
  // Bumped by every change of the plan (x_bar, u_bar, task_point): commit(), retime(), the adapter.
  // An Adjustment remembers the value it was computed for, so it can be committed only once.
  std::uint32_t plan_revision = 0;
};

// True when every number in the nominal is finite and dt_s > 0.
template <typename Scalar, int NX, int NU, int T>
[[nodiscard]] bool nominal_finite(const Nominal<Scalar, NX, NU, T>& n) noexcept {
  if (!is_finite(n.t0_s) || !is_finite(n.dt_s) || !(n.dt_s > Scalar(0))) return false;
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    if (!all_finite(n.x_bar[i]) || !all_finite(n.task_point[i]) || !all_finite(n.task_jacobian[i]) ||
        !all_finite(n.target_weight[i]))
      return false;
  }
  for (int t = 0; t < T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    if (!all_finite(n.u_bar[i]) || !all_finite(n.f_x[i]) || !all_finite(n.f_u[i]) || !all_finite(n.K[i]) ||
        !all_finite(n.Q_uu[i]) || !all_finite(n.l_uu[i]) || !all_finite(n.u_free[i]))
      return false;
  }
  return true;
}

}  // namespace retro::adjust
