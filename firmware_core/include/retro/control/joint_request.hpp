#pragma once
// What the controller's state machine asks of the joints each tick, and how that request becomes the
// next commanded joint state (q, qd, qdd) that the command limits admit.
//
// Two kinds of request:
//  - `accelerate`: a joint acceleration (rad/s^2). Used where the loop is already closed upstream: the
//    DDP feedback law of an acceleration-form plan (u = u_ff + K (x_cmd - x_ref)), braking after a plan
//    ends, and the safe stop (a non-finite request, which clamp_acceleration_command turns into the
//    deceleration to standstill).
//  - `track`: a joint reference (q, qd, qdd) that the commanded state must converge to: holding a pose,
//    the retreat quintic, a velocity-form plan (qd = the plan's velocity), a torque-form plan's path.
//    The acceleration asked of the limits is a cascade of a position and a velocity loop
//        v* = qd_ref + sat(w/2 (q_ref - q_c)),     qdd = qdd_ref + 2 w (v* - qd_c)
//    which for small errors is the critically damped PD qdd = qdd_ref + w^2 e + 2 w e' (bandwidth w),
//    and whose position correction is saturated at the speed from which half the acceleration limit
//    still stops the joint at the reference, sqrt(qdd_max |e|), so a large error (a new plan that
//    starts somewhere else, a pose far away) is closed without overshoot and without bang-bang at the
//    limits.
// Why not clamp_position_command: given only a target position, it must turn every mismatch between the
// target and the commanded state into an acceleration of mismatch / dt^2, so it chases even a feasible
// reference at the acceleration limit; under the torque interface that hunting met the torque-rate limit
// and ran the arm away (docs/results.md). A reference with its velocity and acceleration passes through
// unchanged when the commanded state is on it.
#include <cstdint>

#include "retro/control/command_limits.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::control {

enum class JointRequestKind : std::uint8_t {
  accelerate = 0,  // qdd is the request; q and qd are ignored
  track,           // (q, qd, qdd) is a reference to converge to
};

template <typename Scalar>
struct JointRequest {
  using JV = Vec<Scalar, kLimitJoints>;
  JointRequestKind kind = JointRequestKind::track;
  JV q = JV::Zero();    // rad
  JV qd = JV::Zero();   // rad/s
  JV qdd = JV::Zero();  // rad/s^2

  // Hold a pose at rest.
  [[nodiscard]] static JointRequest hold(const JV& q_hold) noexcept {
    JointRequest r;
    r.q = q_hold;
    return r;
  }
  [[nodiscard]] static JointRequest reference(const JV& q_ref, const JV& qd_ref, const JV& qdd_ref) noexcept {
    JointRequest r;
    r.q = q_ref;
    r.qd = qd_ref;
    r.qdd = qdd_ref;
    return r;
  }
  [[nodiscard]] static JointRequest acceleration(const JV& qdd_req) noexcept {
    JointRequest r;
    r.kind = JointRequestKind::accelerate;
    r.qdd = qdd_req;
    return r;
  }
};

// The joint acceleration a request asks for from the commanded state `cmd` (the cascade above for
// `track`, the request itself for `accelerate`). bandwidth_rad_s is w. A non-finite reference gives a
// non-finite acceleration, which clamp_acceleration_command reports and replaces by braking.
template <typename Scalar>
[[nodiscard]] inline Vec<Scalar, kLimitJoints> requested_acceleration(const JointRequest<Scalar>& r,
                                                                      const CommandLimits<Scalar>& l,
                                                                      const CommandState<Scalar>& cmd,
                                                                      Scalar bandwidth_rad_s) noexcept {
  if (r.kind == JointRequestKind::accelerate) return r.qdd;
  Vec<Scalar, kLimitJoints> a;
  const Scalar kv = Scalar(2) * bandwidth_rad_s;
  const Scalar kq = Scalar(0.5) * bandwidth_rad_s;
  for (int i = 0; i < kLimitJoints; ++i) {
    const Scalar e = r.q(i) - cmd.q(i);
    const Scalar e_abs = e < Scalar(0) ? -e : e;
    // braking at half the acceleration limit covers e in the time the speed sqrt(qdd_max |e|) needs
    const Scalar v_stop = detail::safe_sqrt(l.qdd_max(i) * e_abs);
    Scalar v_corr = kq * e;
    if (v_corr > v_stop) v_corr = v_stop;
    if (v_corr < -v_stop) v_corr = -v_stop;
    a(i) = r.qdd(i) + kv * (r.qd(i) + v_corr - cmd.qd(i));
  }
  return a;
}

// Scale the change of the commanded acceleration, a - qdd_prev, so that the torque rate it implies
// through the joint-space inertia M, |M (a - qdd_prev) / dt|, stays within dtau_budget per joint (the
// torque interface's share of the torque rate limit). The whole change vector is scaled by one factor,
// so a coordinated motion keeps its direction; M couples the joints (the shoulder's torque also pays for
// the elbow's acceleration), which a per-joint jerk limit cannot see. Failures: non-finite or
// non-positive inputs leave `a` unchanged (the clamps that follow still bound it); returns the factor
// applied, in (0, 1].
template <typename Scalar>
inline Scalar scale_for_torque_rate(const Mat<Scalar, kLimitJoints, kLimitJoints>& mass,
                                    const Vec<Scalar, kLimitJoints>& dtau_budget, Scalar dt_s,
                                    const Vec<Scalar, kLimitJoints>& qdd_prev, Vec<Scalar, kLimitJoints>& a) noexcept {
  if (!all_finite(a) || !all_finite(qdd_prev) || !all_finite(mass) || !all_finite(dtau_budget) || !(dt_s > Scalar(0)))
    return Scalar(1);
  const Vec<Scalar, kLimitJoints> change = a - qdd_prev;
  const Vec<Scalar, kLimitJoints> rate = (mass * change) / dt_s;
  Scalar factor = Scalar(1);
  for (int i = 0; i < kLimitJoints; ++i) {
    const Scalar r = rate(i) < Scalar(0) ? -rate(i) : rate(i);
    if (dtau_budget(i) > Scalar(0) && r > dtau_budget(i) && dtau_budget(i) / r < factor) factor = dtau_budget(i) / r;
  }
  if (factor < Scalar(1)) a = qdd_prev + factor * change;
  return factor;
}

// One tick: the request's acceleration through clamp_acceleration_command. `cmd` is advanced to the new
// commanded state and q_out is its position. Failures: as clamp_acceleration_command (a non-finite
// request or bandwidth -> braking to standstill under the limits, status non_finite_input; invalid
// limits or period -> the previous command, status invalid_limits).
template <typename Scalar>
inline CommandLimitStatus command_joint_request(const JointRequest<Scalar>& r, const CommandLimits<Scalar>& l,
                                                Scalar dt_s, Scalar bandwidth_rad_s, CommandState<Scalar>& cmd,
                                                Vec<Scalar, kLimitJoints>& q_out) noexcept {
  const Vec<Scalar, kLimitJoints> a = requested_acceleration(r, l, cmd, bandwidth_rad_s);
  return clamp_acceleration_command(l, dt_s, a, cmd, q_out);
}

}  // namespace retro::control
