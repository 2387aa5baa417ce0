#pragma once
// A planned trajectory as the 1 kHz loop consumes it, and its interpolation between planner nodes.
//
// The planner (DDP, possibly adjusted by RETRO) produces T nodes spaced dt_plan = horizon / T apart:
// states x[0..T], controls u[0..T-1] and feedback gains K[0..T-1]. The controller runs at 1 kHz, so
// between two nodes it interpolates and applies the DDP feedback law
//     u(t) = u[k] + K[k] (x_measured(t) - x_ref(t)),   k = floor((t - t0) / dt_plan)
// where x_ref(t) is the state between the nodes:
//  - velocity form (paper form, NX = 13: q, tcp position, target; u = qd): the discrete dynamics are
//    q[k+1] = q[k] + dt_plan u[k], so the joint reference is the exact piecewise-linear
//    q_ref(t) = q[k] + (t - t_k) u[k] and qd_ref = u[k]; the other state entries are interpolated linearly.
//  - acceleration form (NX = 14: q, qd; u = qdd): exact double-integrator interpolation
//    q_ref = q[k] + s qd[k] + s^2/2 u[k], qd_ref = qd[k] + s u[k], s = t - t_k.
//  - torque form (NX = 14: q, qd; u = tau): x_ref is the linear interpolation of x[k], x[k+1].
// Before t0 the plan holds x[0] (and u[0] for the velocity form is replaced by zero velocity); after
// t0 + T dt_plan it holds x[T] at rest. Both ends are reported in PlanSample::phase.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::control {

enum class PlanForm : std::uint8_t {
  velocity = 0,  // u = joint velocities (rad/s); x = (q, tcp position, target) (the paper form)
  torque,        // u = joint torques (N m); x = (q, qd)
  acceleration,  // u = joint accelerations (rad/s^2); x = (q, qd): the controller's catch problem
};

enum class PlanPhase : std::uint8_t { before_start = 0, inside, after_end };

template <typename Scalar, int NX, int NU, int T>
struct Plan {
  static_assert(is_fixed_dimension<NX> && is_fixed_dimension<NU> && T > 0, "plan dimensions must be fixed");
  static_assert(NU == 7, "the controller drives 7 joints");
  static_assert(NX >= 7, "the state starts with the 7 joint positions");
  using X = Vec<Scalar, NX>;
  using U = Vec<Scalar, NU>;
  using K = Mat<Scalar, NU, NX>;
  static constexpr int kNodes = T;

  PlanForm form = PlanForm::velocity;
  bool valid = false;          // false: never filled, or invalidated by a failure; do not execute
  Scalar t0_s = Scalar(0);     // s, time of node 0 on the controller clock
  Scalar dt_s = Scalar(0.01);  // s, node spacing (horizon / T); > 0 when valid
  std::array<X, static_cast<std::size_t>(T + 1)> x{};
  std::array<U, static_cast<std::size_t>(T)> u{};
  std::array<K, static_cast<std::size_t>(T)> gain{};    // feedback gains (zero: open loop)

  [[nodiscard]] Scalar end_s() const noexcept { return t0_s + dt_s * Scalar(T); }
};

// True when the plan can be executed: valid flag, dt > 0, every number finite.
template <typename Scalar, int NX, int NU, int T>
[[nodiscard]] inline bool plan_is_finite(const Plan<Scalar, NX, NU, T>& p) noexcept {
  if (!is_finite(p.t0_s) || !is_finite(p.dt_s) || !(p.dt_s > Scalar(0))) return false;
  for (int k = 0; k <= T; ++k)
    if (!all_finite(p.x[static_cast<std::size_t>(k)])) return false;
  for (int k = 0; k < T; ++k) {
    if (!all_finite(p.u[static_cast<std::size_t>(k)])) return false;
    if (!all_finite(p.gain[static_cast<std::size_t>(k)])) return false;
  }
  return true;
}

template <typename Scalar, int NX, int NU>
struct PlanSample {
  PlanPhase phase = PlanPhase::before_start;
  int node = 0;                                 // k (0..T-1 inside)
  Scalar tau = Scalar(0);                       // fraction (t - t_k)/dt in [0, 1)
  Vec<Scalar, NX> x_ref = Vec<Scalar, NX>::Zero();
  Vec<Scalar, NU> u_ff = Vec<Scalar, NU>::Zero();    // the nominal control at t
  Mat<Scalar, NU, NX> gain = Mat<Scalar, NU, NX>::Zero();
  Vec<Scalar, 7> q_ref = Vec<Scalar, 7>::Zero();     // rad
  Vec<Scalar, 7> qd_ref = Vec<Scalar, 7>::Zero();    // rad/s
};

// Sample the plan at time t_s. Bounded: O(NX NU), no loop over the nodes.
// Failure: an invalid or non-finite plan (or non-finite t_s) returns false and leaves `out` untouched.
template <typename Scalar, int NX, int NU, int T>
[[nodiscard]] inline bool sample_plan(const Plan<Scalar, NX, NU, T>& p, Scalar t_s,
                                      PlanSample<Scalar, NX, NU>& out) noexcept {
  if (!p.valid || !is_finite(t_s) || !is_finite(p.t0_s) || !(p.dt_s > Scalar(0))) return false;
  const Scalar rel = (t_s - p.t0_s) / p.dt_s;
  if (!is_finite(rel)) return false;
  if (rel < Scalar(0)) {
    out.phase = PlanPhase::before_start;
    out.node = 0;
    out.tau = Scalar(0);
    out.x_ref = p.x[0];
    out.gain = p.gain[0];
    out.u_ff = p.form == PlanForm::torque ? p.u[0] : Vec<Scalar, NU>::Zero();
  } else if (rel >= Scalar(T)) {
    out.phase = PlanPhase::after_end;
    out.node = T - 1;
    out.tau = Scalar(1);
    out.x_ref = p.x[T];
    out.gain = p.gain[T - 1];
    out.u_ff = p.form == PlanForm::torque ? p.u[T - 1] : Vec<Scalar, NU>::Zero();
  } else {
    int k = static_cast<int>(rel);
    if (k > T - 1) k = T - 1;
    if (k < 0) k = 0;
    const Scalar f = rel - Scalar(k);
    const auto ks = static_cast<std::size_t>(k);
    out.phase = PlanPhase::inside;
    out.node = k;
    out.tau = f;
    out.x_ref = (Scalar(1) - f) * p.x[ks] + f * p.x[ks + 1];
    out.gain = p.gain[ks];
    out.u_ff = p.u[ks];
    if (p.form == PlanForm::velocity) {
      // exact integration of the discrete velocity dynamics within the node
      out.x_ref.template head<7>() = p.x[ks].template head<7>() + (f * p.dt_s) * p.u[ks].template head<7>();
    } else if constexpr (NX >= 14) {
      if (p.form == PlanForm::acceleration) {
        const Scalar s = f * p.dt_s;
        out.x_ref.template head<7>() = p.x[ks].template head<7>() + s * p.x[ks].template segment<7>(7) +
                                       (Scalar(0.5) * s * s) * p.u[ks].template head<7>();
        out.x_ref.template segment<7>(7) = p.x[ks].template segment<7>(7) + s * p.u[ks].template head<7>();
      }
    }
  }
  out.q_ref = out.x_ref.template head<7>();
  if (p.form == PlanForm::velocity) {
    out.qd_ref = out.u_ff.template head<7>();
  } else if constexpr (NX >= 14) {
    out.qd_ref = out.x_ref.template segment<7>(7);
  } else {
    out.qd_ref.setZero();
  }
  return true;
}

// The DDP feedback law u = u_ff + K (x_measured - x_ref). Failure: a non-finite x_measured returns
// false and sets u = u_ff (the open-loop nominal, finite).
template <typename Scalar, int NX, int NU>
inline bool apply_feedback(const PlanSample<Scalar, NX, NU>& s, const Vec<Scalar, NX>& x_measured,
                           Vec<Scalar, NU>& u) noexcept {
  u = s.u_ff;
  if (!all_finite(x_measured)) return false;
  const Vec<Scalar, NX> dx = x_measured - s.x_ref;
  u.noalias() += s.gain * dx;
  if (all_finite(u)) return true;
  u = s.u_ff;
  return false;
}

}  // namespace retro::control
