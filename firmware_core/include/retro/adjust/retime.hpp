#pragma once
// Re-timing (the paper's temporal adaptation, docs/retro_math.md section 9): when the predicted
// intercept time moves, the remaining plan [now, old end] is stretched or compressed onto a fresh T-step
// grid [now, new end] with dt' = (new_end - now) / T. The horizon keeps its T knots; dt changes.
// Knot i of the new plan is the old plan at phase i/T of the remaining time:
//   tau_i = now + (i / T) (old_end - now),   x'_i = x_bar(tau_i) (linear between knots),
//   u'_i  = sigma^m u_bar(tau_{i+1/2}) (linear between interval midpoints, held at the ends),
//   sigma = (old_end - now) / (new_end - now)  (> 1: the plan must run faster),
// with m = 1 for RetimeMode::preserve_path (velocity controls: the same geometric path in the new time;
// the state components marked in rate_mask, e.g. joint velocities, are scaled by sigma too) and m = 0 for
// RetimeMode::preserve_controls (controls resampled unchanged, e.g. torques as a warm start for DDP).
// The linearisation is resampled from the nearest old interval and rescaled to the new dt to first
// order for dynamics whose input enters through dt (f_u, l_uu, Q_uu scale by dt'/dt; f_x, K kept);
// it is approximate, so linearisation_revision is bumped: re-prepare the sensitivity cache, and let
// the DDP re-linearise (one warm-started iteration) when the budget allows. Beliefs are not touched:
// the caller re-predicts them on the new grid (t0' = now, dt').
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::adjust {

enum class RetimeMode : std::uint8_t { preserve_path = 0, preserve_controls = 1 };

template <typename Scalar>
struct RetimeReport {
  AdjustStatus status = AdjustStatus::ok;
  Scalar dt_s = Scalar(0);    // the re-timed knot spacing, s
  Scalar sigma = Scalar(1);   // time compression (old remaining / re-timed remaining)
};

// Re-times `in` into `out` (must be different objects). now_s in [in.t0_s, in.t0_s + T in.dt_s), new_end_s >
// now_s. rate_mask(i) = 1 marks state components that are rates (scaled by sigma in preserve_path mode).
// Failure modes: aliasing (&in == &out), invalid_input (non-finite or out-of-range times, non-finite
// nominal or mask, dt' not finite and positive). On failure `out` is left unchanged.
template <typename Scalar, int NX, int NU, int T>
RetimeReport<Scalar> retime_plan(const Nominal<Scalar, NX, NU, T>& in, Scalar now_s, Scalar new_end_s, RetimeMode mode,
                                 const Vec<Scalar, NX>& rate_mask, Nominal<Scalar, NX, NU, T>& out) noexcept {
  RetimeReport<Scalar> rep;
  if (&in == &out) {
    rep.status = AdjustStatus::aliasing;
    return rep;
  }
  const Scalar old_end = in.t0_s + Scalar(T) * in.dt_s;
  if (!nominal_finite(in) || !is_finite(now_s) || !is_finite(new_end_s) || !all_finite(rate_mask) ||
      now_s < in.t0_s || !(now_s < old_end) || !(new_end_s > now_s) ||
      (mode != RetimeMode::preserve_path && mode != RetimeMode::preserve_controls)) {
    rep.status = AdjustStatus::invalid_input;
    return rep;
  }
  const Scalar d_old = old_end - now_s;
  const Scalar d_new = new_end_s - now_s;
  const Scalar dt_new = d_new / Scalar(T);
  const Scalar sigma = d_old / d_new;
  const Scalar rho = dt_new / in.dt_s;  // dt' / dt
  if (!is_finite(dt_new) || !(dt_new > Scalar(0)) || !is_finite(sigma) || !is_finite(rho)) {
    rep.status = AdjustStatus::invalid_input;
    return rep;
  }
  using std::floor;
  const Scalar ctrl_scale = mode == RetimeMode::preserve_path ? sigma : Scalar(1);
  Vec<Scalar, NX> state_scale;
  for (int k = 0; k < NX; ++k) state_scale(k) = (mode == RetimeMode::preserve_path && rate_mask(k) != Scalar(0)) ? sigma : Scalar(1);
  // Knots: fractional old index phi in [0, T].
  for (int i = 0; i <= T; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    Scalar phi = (now_s - in.t0_s + (Scalar(i) / Scalar(T)) * d_old) / in.dt_s;
    if (phi < Scalar(0)) phi = Scalar(0);
    if (phi > Scalar(T)) phi = Scalar(T);
    int j = static_cast<int>(floor(phi));
    if (j >= T) j = T - 1;
    const Scalar w = phi - Scalar(j);
    const auto j0 = static_cast<std::size_t>(j);
    const auto j1 = j0 + 1;
    out.x_bar[ii] = ((Scalar(1) - w) * in.x_bar[j0] + w * in.x_bar[j1]).cwiseProduct(state_scale);
    out.task_point[ii] = (Scalar(1) - w) * in.task_point[j0] + w * in.task_point[j1];
    out.task_jacobian[ii] = (Scalar(1) - w) * in.task_jacobian[j0] + w * in.task_jacobian[j1];
    out.target_weight[ii] = (Scalar(1) - w) * in.target_weight[j0] + w * in.target_weight[j1];
  }
  // Intervals: old time at the new interval's midpoint, in old interval-midpoint coordinates.
  for (int i = 0; i < T; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const Scalar phi = (now_s - in.t0_s + ((Scalar(i) + Scalar(0.5)) / Scalar(T)) * d_old) / in.dt_s;
    Scalar c = phi - Scalar(0.5);  // 0 at the first old interval's midpoint
    if (c < Scalar(0)) c = Scalar(0);
    if (c > Scalar(T - 1)) c = Scalar(T - 1);
    int j = static_cast<int>(floor(c));
    if (j >= T - 1) j = T - 1;
    const Scalar w = c - Scalar(j);
    const auto j0 = static_cast<std::size_t>(j);
    const auto j1 = j + 1 < T ? j0 + 1 : j0;
    out.u_bar[ii] = ctrl_scale * ((Scalar(1) - w) * in.u_bar[j0] + w * in.u_bar[j1]);
    int jn = static_cast<int>(floor(phi));  // nearest (containing) old interval
    if (jn < 0) jn = 0;
    if (jn > T - 1) jn = T - 1;
    const auto n = static_cast<std::size_t>(jn);
    out.f_x[ii] = in.f_x[n];
    out.f_u[ii] = rho * in.f_u[n];
    out.K[ii] = in.K[n];
    out.Q_uu[ii] = rho * in.Q_uu[n];
    out.l_uu[ii] = rho * in.l_uu[n];
    out.u_free[ii] = in.u_free[n];
  }
  out.t0_s = now_s;
  out.dt_s = dt_new;
  out.linearisation_revision = in.linearisation_revision + 1u;
  out.plan_revision = in.plan_revision + 1u;
  rep.dt_s = dt_new;
  rep.sigma = sigma;
  return rep;
}

}  // namespace retro::adjust
