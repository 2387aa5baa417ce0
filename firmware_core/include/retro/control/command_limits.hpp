#pragma once
// Joint command limits and the clamps that enforce them on every command the controller sends.
//
// What is limited (per joint, SI): position q in [q_min, q_max] (rad), velocity |qd| <= qd_max (rad/s),
// acceleration |qdd| <= qdd_max (rad/s^2), jerk |dqdd/dt| <= jerk_max (rad/s^3), torque |tau| <= tau_max
// (N m) and torque rate |dtau/dt| <= dtau_max (N m/s).
//
// Why this shape: a position or velocity command is made admissible by a cascade (jerk, then
// acceleration, then velocity, then position) applied to the finite differences against the previous
// *commanded* state, so the command stream itself satisfies every derivative limit whatever the planner
// asked for. The velocity bound also shrinks near a position limit to the speed from which the joint can
// still stop before the limit at qdd_max (v <= sqrt(2 qdd_max d)), so a position limit is never hit at speed.
// A torque command is clamped in rate first, then in magnitude (the magnitude wins).
//
// NaN safety: a non-finite requested value never reaches the output. The clamp then holds the previous
// command (position/velocity: decelerate at the limits toward standstill; torque: hold the previous
// torque) and returns CommandLimitStatus::non_finite_input. Every sqrt argument is clamped at zero first.
// The limits themselves are checked once by validate(); clamps with invalid limits return invalid_limits
// and output the previous (already admissible) command unchanged.
#include <cmath>
#include <cstdint>
#include <limits>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::control {

inline constexpr int kLimitJoints = 7;

enum class CommandLimitStatus : std::uint8_t {
  ok = 0,            // the request was admissible, output == request
  clamped,           // at least one limit was active; output is admissible and finite
  non_finite_input,  // the request held NaN/inf; output = safe fallback (see each function)
  invalid_limits,    // limits not finite/positive or q_min >= q_max, or dt <= 0; output = previous command
};

[[nodiscard]] constexpr const char* to_string(CommandLimitStatus s) noexcept {
  switch (s) {
    case CommandLimitStatus::ok: return "ok";
    case CommandLimitStatus::clamped: return "clamped";
    case CommandLimitStatus::non_finite_input: return "non_finite_input";
    case CommandLimitStatus::invalid_limits: return "invalid_limits";
  }
  return "unknown";
}

template <typename Scalar>
struct CommandLimits {
  using JV = Vec<Scalar, kLimitJoints>;
  JV q_min = JV::Constant(Scalar(-1));    // rad
  JV q_max = JV::Constant(Scalar(1));     // rad
  JV qd_max = JV::Constant(Scalar(1));    // rad/s
  JV qdd_max = JV::Constant(Scalar(1));   // rad/s^2
  JV jerk_max = JV::Constant(Scalar(1));  // rad/s^3
  JV tau_max = JV::Constant(Scalar(1));   // N m
  JV dtau_max = JV::Constant(Scalar(1));  // N m/s
};

// The Franka Emika Panda's published joint limits (Franka Control Interface documentation,
// "Robot and interface specifications"). Kept here so that the controller needs nothing else; when the
// arm model is available, limits_from_model() copies the model's own limits instead.
template <typename Scalar>
[[nodiscard]] inline CommandLimits<Scalar> panda_command_limits() noexcept {
  CommandLimits<Scalar> l;
  l.q_max << Scalar(2.8973), Scalar(1.7628), Scalar(2.8973), Scalar(-0.0698), Scalar(2.8973), Scalar(3.7525),
      Scalar(2.8973);
  l.q_min << Scalar(-2.8973), Scalar(-1.7628), Scalar(-2.8973), Scalar(-3.0718), Scalar(-2.8973), Scalar(-0.0175),
      Scalar(-2.8973);
  l.qd_max << Scalar(2.175), Scalar(2.175), Scalar(2.175), Scalar(2.175), Scalar(2.61), Scalar(2.61), Scalar(2.61);
  l.qdd_max << Scalar(15), Scalar(7.5), Scalar(10), Scalar(12.5), Scalar(15), Scalar(20), Scalar(20);
  l.jerk_max << Scalar(7500), Scalar(3750), Scalar(5000), Scalar(6250), Scalar(7500), Scalar(10000), Scalar(10000);
  l.tau_max << Scalar(87), Scalar(87), Scalar(87), Scalar(87), Scalar(12), Scalar(12), Scalar(12);
  l.dtau_max = CommandLimits<Scalar>::JV::Constant(Scalar(1000));
  return l;
}

// Copy limits from any model type with the members q_min, q_max, qd_max, qdd_max, jerk_max, tau_max,
// dtau_max (retro::model::ArmModel has them).
template <typename Scalar, typename Model>
[[nodiscard]] inline CommandLimits<Scalar> limits_from_model(const Model& m) noexcept {
  CommandLimits<Scalar> l;
  for (int i = 0; i < kLimitJoints; ++i) {
    l.q_min(i) = Scalar(m.q_min(i));
    l.q_max(i) = Scalar(m.q_max(i));
    l.qd_max(i) = Scalar(m.qd_max(i));
    l.qdd_max(i) = Scalar(m.qdd_max(i));
    l.jerk_max(i) = Scalar(m.jerk_max(i));
    l.tau_max(i) = Scalar(m.tau_max(i));
    l.dtau_max(i) = Scalar(m.dtau_max(i));
  }
  return l;
}

// True when every limit is finite, every bound positive and q_min < q_max. Failure: returns false.
template <typename Scalar>
[[nodiscard]] inline bool validate(const CommandLimits<Scalar>& l) noexcept {
  if (!all_finite(l.q_min) || !all_finite(l.q_max) || !all_finite(l.qd_max) || !all_finite(l.qdd_max) ||
      !all_finite(l.jerk_max) || !all_finite(l.tau_max) || !all_finite(l.dtau_max))
    return false;
  for (int i = 0; i < kLimitJoints; ++i) {
    if (!(l.q_min(i) < l.q_max(i))) return false;
    if (!(l.qd_max(i) > Scalar(0)) || !(l.qdd_max(i) > Scalar(0)) || !(l.jerk_max(i) > Scalar(0)) ||
        !(l.tau_max(i) > Scalar(0)) || !(l.dtau_max(i) > Scalar(0)))
      return false;
  }
  return true;
}

namespace detail {
template <typename Scalar>
[[nodiscard]] constexpr Scalar clamp_scalar(Scalar v, Scalar lo, Scalar hi) noexcept {
  // lo <= hi is guaranteed by the callers; v is finite.
  return v < lo ? lo : (v > hi ? hi : v);
}
template <typename Scalar>
[[nodiscard]] inline Scalar safe_sqrt(Scalar x) noexcept {
  using std::sqrt;
  return x > Scalar(0) ? sqrt(x) : Scalar(0);
}
// Speed bounds of joint i at position q: |qd| <= qd_max, shrunk near each position limit to the speed
// from which qdd_max still stops the joint before it (v <= sqrt(2 qdd_max d)).
template <typename Scalar>
inline void velocity_bounds(const CommandLimits<Scalar>& l, int i, Scalar q, Scalar& lo, Scalar& hi) noexcept {
  const Scalar up = safe_sqrt(Scalar(2) * l.qdd_max(i) * (l.q_max(i) - q));
  const Scalar dn = safe_sqrt(Scalar(2) * l.qdd_max(i) * (q - l.q_min(i)));
  hi = up < l.qd_max(i) ? up : l.qd_max(i);
  lo = dn < l.qd_max(i) ? -dn : -l.qd_max(i);
}
// The positions joint i may move to from q: [q_min, q_max], widened to q when q is already outside (a
// joint that starts outside may only move back inward).
template <typename Scalar>
inline void position_range(const CommandLimits<Scalar>& l, int i, Scalar q, Scalar& q_lo, Scalar& q_hi) noexcept {
  q_lo = q < l.q_min(i) ? q : l.q_min(i);
  q_hi = q > l.q_max(i) ? q : l.q_max(i);
}
}  // namespace detail

// The commanded kinematic state the clamps difference against (what was SENT last tick).
template <typename Scalar>
struct CommandState {
  using JV = Vec<Scalar, kLimitJoints>;
  JV q = JV::Zero();    // rad
  JV qd = JV::Zero();   // rad/s
  JV qdd = JV::Zero();  // rad/s^2
};

// Make a joint VELOCITY request admissible. `prev` is the previous commanded state and is advanced to
// the new one (q integrates the admissible velocity). Cascade per joint: jerk, acceleration, velocity
// (including the stopping-distance bound toward each position limit), position.
// Failures: non_finite_input -> the request is replaced by zero velocity (decelerate under the limits);
// invalid_limits or dt_s <= 0 / non-finite -> prev unchanged, out = prev.qd.
template <typename Scalar>
inline CommandLimitStatus clamp_velocity_command(const CommandLimits<Scalar>& l, Scalar dt_s,
                                                 const Vec<Scalar, kLimitJoints>& qd_request, CommandState<Scalar>& prev,
                                                 Vec<Scalar, kLimitJoints>& qd_out) noexcept {
  if (!is_finite(dt_s) || !(dt_s > Scalar(0)) || !validate(l) || !all_finite(prev.q) || !all_finite(prev.qd) ||
      !all_finite(prev.qdd)) {
    qd_out = all_finite(prev.qd) ? prev.qd : Vec<Scalar, kLimitJoints>::Zero();
    return CommandLimitStatus::invalid_limits;
  }
  const bool finite_request = all_finite(qd_request);
  bool clamped = false;
  for (int i = 0; i < kLimitJoints; ++i) {
    const Scalar want = finite_request ? qd_request(i) : Scalar(0);
    // jerk
    const Scalar qdd_want = (want - prev.qd(i)) / dt_s;
    const Scalar jerk_want = (qdd_want - prev.qdd(i)) / dt_s;
    const Scalar jerk = detail::clamp_scalar(jerk_want, -l.jerk_max(i), l.jerk_max(i));
    bool active = jerk != jerk_want;
    const Scalar qdd_j = active ? prev.qdd(i) + jerk * dt_s : qdd_want;
    const Scalar qdd = detail::clamp_scalar(qdd_j, -l.qdd_max(i), l.qdd_max(i));
    active = active || qdd != qdd_j;
    const Scalar qd_a = active ? prev.qd(i) + qdd * dt_s : want;
    // velocity magnitude and stopping distance to each position limit
    Scalar lo, hi;
    detail::velocity_bounds(l, i, prev.q(i), lo, hi);
    Scalar qd = detail::clamp_scalar(qd_a, lo, hi);
    active = active || qd != qd_a;
    // position: inside [q_min, q_max]; a joint that starts outside may only move back inward
    Scalar q_lo, q_hi;
    detail::position_range(l, i, prev.q(i), q_lo, q_hi);
    const Scalar q_free = prev.q(i) + qd * dt_s;
    const Scalar q = detail::clamp_scalar(q_free, q_lo, q_hi);
    if (q != q_free) {
      active = true;
      qd = (q - prev.q(i)) / dt_s;
    }
    if (active) clamped = true;
    prev.qdd(i) = active ? (qd - prev.qd(i)) / dt_s : qdd_want;
    prev.qd(i) = qd;
    prev.q(i) = q;
    qd_out(i) = qd;
  }
  if (!finite_request) return CommandLimitStatus::non_finite_input;
  return clamped ? CommandLimitStatus::clamped : CommandLimitStatus::ok;
}

// Make a joint POSITION request admissible: the request is turned into the velocity (q_request -
// prev.q)/dt and passed through clamp_velocity_command, so the same cascade applies.
// Failures: non_finite_input -> the joint decelerates toward standstill under the limits (q_out is the
// resulting admissible position); invalid_limits -> q_out = prev.q.
template <typename Scalar>
inline CommandLimitStatus clamp_position_command(const CommandLimits<Scalar>& l, Scalar dt_s,
                                                 const Vec<Scalar, kLimitJoints>& q_request, CommandState<Scalar>& prev,
                                                 Vec<Scalar, kLimitJoints>& q_out) noexcept {
  if (!is_finite(dt_s) || !(dt_s > Scalar(0))) {
    q_out = prev.q;
    return CommandLimitStatus::invalid_limits;
  }
  Vec<Scalar, kLimitJoints> v;
  const bool finite_request = all_finite(q_request);
  if (finite_request) {
    // bounded so that a huge but finite request cannot overflow to inf in the differences
    constexpr Scalar kBig = Scalar(1e6);  // rad/s, far above any joint's limit
    for (int i = 0; i < kLimitJoints; ++i)
      v(i) = detail::clamp_scalar((q_request(i) - prev.q(i)) / dt_s, -kBig, kBig);
  } else {
    v.setConstant(std::numeric_limits<Scalar>::quiet_NaN());
  }
  Vec<Scalar, kLimitJoints> v_out;
  const CommandLimitStatus st = clamp_velocity_command(l, dt_s, v, prev, v_out);
  q_out = prev.q;
  if (st == CommandLimitStatus::ok && finite_request) {
    // exact: return the request itself when nothing clamped (avoids a round-off difference)
    q_out = q_request;
    prev.q = q_request;
  }
  return st;
}

// Time constant (s) of the braking that replaces a non-finite acceleration request: the speed decays
// as exp(-t / 25 ms) once below qdd_max x 25 ms, and at the acceleration limit above that.
inline constexpr double kBrakeTimeConstant_s = 0.025;

// Make a joint ACCELERATION request admissible and integrate it exactly over one period (constant
// acceleration: q' = q + dt qd + dt^2/2 a, qd' = qd + dt a). `prev` is advanced to the new commanded state
// and q_out = prev.q. Cascade per joint: jerk, acceleration, velocity (including the stopping-distance
// bound toward each position limit), position. Unlike clamp_position_command, which sees a position only
// and so turns any mismatch into an acceleration of mismatch / dt^2, this one is given the acceleration
// itself: a consistent request passes through unchanged and a clamp never chases (no bang-bang).
// Failures: non_finite_input -> the request is replaced by the damped deceleration to standstill,
// -qd / kBrakeTimeConstant_s, under the jerk and acceleration limits (a deadbeat -qd/dt would overshoot
// zero speed under the jerk limit and chatter around it); invalid_limits or dt_s <= 0 / non-finite, or a non-finite prev
// -> prev unchanged, q_out = prev.q (or zero if prev.q is itself non-finite).
template <typename Scalar>
inline CommandLimitStatus clamp_acceleration_command(const CommandLimits<Scalar>& l, Scalar dt_s,
                                                     const Vec<Scalar, kLimitJoints>& qdd_request,
                                                     CommandState<Scalar>& prev, Vec<Scalar, kLimitJoints>& q_out) noexcept {
  if (!is_finite(dt_s) || !(dt_s > Scalar(0)) || !validate(l) || !all_finite(prev.q) || !all_finite(prev.qd) ||
      !all_finite(prev.qdd)) {
    q_out = all_finite(prev.q) ? prev.q : Vec<Scalar, kLimitJoints>::Zero();
    return CommandLimitStatus::invalid_limits;
  }
  const bool finite_request = all_finite(qdd_request);
  bool clamped = false;
  for (int i = 0; i < kLimitJoints; ++i) {
    const Scalar want = finite_request ? qdd_request(i) : -prev.qd(i) / Scalar(kBrakeTimeConstant_s);
    // jerk, then acceleration
    const Scalar step = l.jerk_max(i) * dt_s;
    Scalar a = detail::clamp_scalar(want, prev.qdd(i) - step, prev.qdd(i) + step);
    a = detail::clamp_scalar(a, -l.qdd_max(i), l.qdd_max(i));
    // velocity magnitude and the stopping distance to each position limit
    Scalar lo, hi;
    detail::velocity_bounds(l, i, prev.q(i), lo, hi);
    // Approach a velocity bound with the acceleration already ramping down at the jerk limit, so the bound
    // is met without a jerk jump: a is at most the root of a^2 / (2 J) + a dt = (speed left to the
    // bound). That keeps a dt below the speed left (the bound is never crossed within a tick), and the
    // next tick's root is at least a - J dt (reachable under the jerk limit), so once inside it stays so.
    const Scalar a_up = -step + detail::safe_sqrt(step * step + Scalar(2) * l.jerk_max(i) * (hi - prev.qd(i)));
    const Scalar a_dn = step - detail::safe_sqrt(step * step + Scalar(2) * l.jerk_max(i) * (prev.qd(i) - lo));
    if (a > a_up) a = a_up > prev.qdd(i) - step ? a_up : prev.qdd(i) - step;
    if (a < a_dn) a = a_dn < prev.qdd(i) + step ? a_dn : prev.qdd(i) + step;
    bool active = a != want;
    const Scalar qd_free = prev.qd(i) + a * dt_s;
    Scalar qd = detail::clamp_scalar(qd_free, lo, hi);
    if (qd != qd_free) {
      active = true;
      a = (qd - prev.qd(i)) / dt_s;
    }
    // position: inside [q_min, q_max]; a joint that starts outside may only move back inward, and a
    // joint that reaches a bound stops there
    Scalar q_lo, q_hi;
    detail::position_range(l, i, prev.q(i), q_lo, q_hi);
    const Scalar q_free = prev.q(i) + dt_s * (prev.qd(i) + Scalar(0.5) * dt_s * a);
    const Scalar q = detail::clamp_scalar(q_free, q_lo, q_hi);
    if (q != q_free) {
      active = true;
      qd = Scalar(0);
      a = -prev.qd(i) / dt_s;
    }
    if (active) clamped = true;
    prev.q(i) = q;
    prev.qd(i) = qd;
    prev.qdd(i) = a;
    q_out(i) = q;
  }
  if (!finite_request) return CommandLimitStatus::non_finite_input;
  return clamped ? CommandLimitStatus::clamped : CommandLimitStatus::ok;
}

// Make a TORQUE request admissible: rate first (against tau_prev, the torque sent last tick), then
// magnitude. Failures: non_finite_input -> tau_out = the previous torque moved toward zero at the rate
// limit (or zero if tau_prev is itself non-finite); invalid_limits -> tau_out = tau_prev (or zero if not
// finite). tau_prev is updated to tau_out.
template <typename Scalar>
inline CommandLimitStatus clamp_torque_command(const CommandLimits<Scalar>& l, Scalar dt_s,
                                               const Vec<Scalar, kLimitJoints>& tau_request,
                                               Vec<Scalar, kLimitJoints>& tau_prev,
                                               Vec<Scalar, kLimitJoints>& tau_out) noexcept {
  if (!all_finite(tau_prev)) tau_prev.setZero();
  if (!is_finite(dt_s) || !(dt_s > Scalar(0)) || !validate(l)) {
    tau_out = tau_prev;
    return CommandLimitStatus::invalid_limits;
  }
  const bool finite_request = all_finite(tau_request);
  bool clamped = false;
  for (int i = 0; i < kLimitJoints; ++i) {
    const Scalar want = finite_request ? tau_request(i) : Scalar(0);
    const Scalar step = l.dtau_max(i) * dt_s;
    Scalar t = detail::clamp_scalar(want, tau_prev(i) - step, tau_prev(i) + step);
    t = detail::clamp_scalar(t, -l.tau_max(i), l.tau_max(i));
    if (t != want) clamped = true;
    tau_out(i) = t;
  }
  tau_prev = tau_out;
  if (!finite_request) return CommandLimitStatus::non_finite_input;
  return clamped ? CommandLimitStatus::clamped : CommandLimitStatus::ok;
}

}  // namespace retro::control
