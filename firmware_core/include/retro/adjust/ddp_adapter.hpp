#pragma once
// Adapter from a DDP solution (retro/ddp/solution.hpp) to the adjustment's Nominal.
//   nominal_from_ddp  copies x_bar, u_bar, f_x, f_u, K, Q_uu and the clamped mask (u_free = 1 - clamped
//                     bit), evaluates R_t = l_uu at the nominal with the problem's running_derivatives,
//                     sets t0/dt and bumps both revisions. The DDP's K, V_xx (and so the next stage's
//                     Q_uu) come from the Levenberg-Marquardt-regularised Q_uu + mu I (mu =
//                     sol.regularisation); the sensitivity form is the exact derivative of the DDP optimum
//                     only for mu -> 0. With mu above kMaxExactRegularisation the Nominal is still filled
//                     and usable, and the status says ddp_regularised (the sensitivity is then that of the
//                     regularised problem: re-solve, or lower the DDP's stopping tolerance less aggressively:
//                     a tolerance below rounding makes the solver grow mu until it stops). The target coupling (task_point, task_jacobian,
//                     target_weight) depends on how the problem's cost sees the target: the shipped Panda
//                     problems fill it with set_target_coupling (panda_coupling.hpp); any other problem
//                     fills the three arrays itself (docs/retro_math.md section 1).
#include <cstddef>
#include <cstdint>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/ddp/solution.hpp"
#include "retro/ddp/status.hpp"

namespace retro::adjust {

// Scratch for nominal_from_ddp (one running node's derivatives).
template <ddp::Problem P>
struct DdpAdapterScratch {
  using S = typename P::Scalar;
  Mat<S, P::NX, P::NX> f_x = Mat<S, P::NX, P::NX>::Zero();
  Mat<S, P::NX, P::NU> f_u = Mat<S, P::NX, P::NU>::Zero();
  Vec<S, P::NX> l_x = Vec<S, P::NX>::Zero();
  Vec<S, P::NU> l_u = Vec<S, P::NU>::Zero();
  Mat<S, P::NX, P::NX> l_xx = Mat<S, P::NX, P::NX>::Zero();
  Mat<S, P::NU, P::NU> l_uu = Mat<S, P::NU, P::NU>::Zero();
  Mat<S, P::NU, P::NX> l_ux = Mat<S, P::NU, P::NX>::Zero();
};

inline constexpr double kMaxExactRegularisation = 1e-6;

// Returns ok, or ddp_regularised (n filled, see above). Failure modes: invalid_input (the solution has no plan, i.e. !ddp::has_plan(sol.status), or a
// non-finite number, or dt_s <= 0). On failure n is unchanged.
template <ddp::Problem P, int T>
AdjustStatus nominal_from_ddp(const P& problem, typename P::Data& data, DdpAdapterScratch<P>& scratch,
                              const ddp::Solution<P, T>& sol, typename P::Scalar t0_s, typename P::Scalar dt_s,
                              Nominal<typename P::Scalar, P::NX, P::NU, T>& n) noexcept {
  using S = typename P::Scalar;
  constexpr int NU = P::NU;
  static_assert(NU <= 32, "the DDP's clamped mask holds 32 controls");
  if (!ddp::has_plan(sol.status) || !is_finite(t0_s) || !is_finite(dt_s) || !(dt_s > S(0)))
    return AdjustStatus::invalid_input;
  constexpr auto kT = static_cast<std::size_t>(T);
  for (std::size_t t = 0; t <= kT; ++t)
    if (!all_finite(sol.x_bar[t])) return AdjustStatus::invalid_input;
  for (std::size_t t = 0; t < kT; ++t)
    if (!all_finite(sol.u_bar[t]) || !all_finite(sol.K[t]) || !all_finite(sol.Q_uu[t]) || !all_finite(sol.f_x[t]) ||
        !all_finite(sol.f_u[t]))
      return AdjustStatus::invalid_input;
  // R_t first (needs the problem), so that a failure leaves n unchanged.
  ddp::RunningDerivatives<S, P::NX, P::NU> rd{scratch.f_x, scratch.f_u, scratch.l_x, scratch.l_u,
                                              scratch.l_xx, scratch.l_uu, scratch.l_ux};
  for (int t = 0; t < T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    (void)problem.running_derivatives(data, sol.x_bar[i], sol.u_bar[i], t, rd);
    if (!all_finite(scratch.l_uu)) return AdjustStatus::invalid_input;
    n.l_uu[i] = scratch.l_uu;
  }
  for (std::size_t t = 0; t <= kT; ++t) n.x_bar[t] = sol.x_bar[t];
  for (std::size_t t = 0; t < kT; ++t) {
    n.u_bar[t] = sol.u_bar[t];
    n.f_x[t] = sol.f_x[t];
    n.f_u[t] = sol.f_u[t];
    n.K[t] = sol.K[t];
    n.Q_uu[t] = sol.Q_uu[t];
    for (int j = 0; j < NU; ++j)
      n.u_free[t](j) = ((sol.clamped[t] >> static_cast<std::uint32_t>(j)) & 1u) != 0u ? S(0) : S(1);
  }
  n.t0_s = t0_s;
  n.dt_s = dt_s;
  ++n.linearisation_revision;
  ++n.plan_revision;
  return sol.regularisation > S(kMaxExactRegularisation) ? AdjustStatus::ddp_regularised : AdjustStatus::ok;
}

}  // namespace retro::adjust
