#pragma once
// After an adjustment, the adjusted plan becomes the nominal and the posterior becomes the prior
// (docs/retro_math.md section 8):
//   u_bar <- u_bar + delta_u,  x_bar <- x_bar + delta_x,  p_t <- p_t + H_t delta_x_t (first order),
//   prior <- posterior,  plan_revision += 1.
// The linearisation (f_x, f_u, K, Q_uu, l_uu, H_t) is kept: it is first-order accurate around the new
// nominal; the DDP re-linearises when the controller re-plans (and bumps linearisation_revision).
#include <cstddef>
#include <span>
#include <type_traits>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/belief_shift.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/core/finite.hpp"

namespace retro::adjust {

// Failure modes: adjustment_not_ok (a.status != ok, or a was computed for another plan_revision, e.g. it
// was already committed), invalid_input (non-finite adjustment or posterior). On failure nothing changes.
template <typename Scalar, int NX, int NU, int T>
AdjustStatus commit_adjustment(Nominal<Scalar, NX, NU, T>& n,
                               MutableBeliefArg<Scalar, T> prior,
                               BeliefArg<Scalar, T> posterior, const Adjustment<Scalar, NX, NU, T>& a) noexcept {
  if (a.status != AdjustStatus::ok || a.plan_revision != n.plan_revision) return AdjustStatus::adjustment_not_ok;
  constexpr auto kT = static_cast<std::size_t>(T);
  for (std::size_t t = 0; t <= kT; ++t) {
    if (!all_finite(a.delta_x[t]) || !all_finite(posterior[t].mean) || !all_finite(posterior[t].covariance))
      return AdjustStatus::invalid_input;
    if (t < kT && !all_finite(a.delta_u[t])) return AdjustStatus::invalid_input;
  }
  for (std::size_t t = 0; t <= kT; ++t) {
    if (t < kT) n.u_bar[t] += a.delta_u[t];
    n.x_bar[t] += a.delta_x[t];
    n.task_point[t].noalias() += n.task_jacobian[t] * a.delta_x[t];
    prior[t] = posterior[t];
  }
  ++n.plan_revision;
  return AdjustStatus::ok;
}

}  // namespace retro::adjust
