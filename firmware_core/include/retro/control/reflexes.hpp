#pragma once
// Reflexes: checks on what the arm actually does (the measured joint state and torque), in the spirit of
// libfranka's reflexes. The command limits (command_limits.hpp) keep every command admissible; these
// catch the arm doing something the commands did not ask for: a joint beyond its position limit, a
// joint faster than its velocity limit, a torque beyond the joint's limit, the measured position far
// from the commanded one, the hand or the elbow faster than the Panda's Cartesian limit, and a collision.
//
// Collision: a generalised-momentum observer (De Luca et al.) estimates the external joint torque
//   r = K ( p(t) - p(0) - integral( tau_m - C(q,qd) qd - g(q) - tau_f(qd) + dM/dt qd + r ) dt ),  p = M(q) qd,
// which follows tau_ext through a first-order lag of bandwidth K (observer_gain_per_s) and needs no joint
// acceleration. d/dt (M qd) = M qdd + dM/dt qd, so the dM/dt qd term is integrated as the increments
// (M_k - M_{k-1}) times the mean velocity: no numerical derivative of M. tau_m is the measured joint
// torque in the hal torque convention (total joint torque, friction not included), tau_f the model's
// friction. A payload heavier than the model's shows as an external torque too.
//
// Every check reads the measurement only: the monitor never changes a command, and while nothing trips
// the controller's command stream is the same bit for bit as without it. Fixed size, no allocation, a
// bounded amount of work per tick (one CRBA, one RNEA, friction, forward kinematics, two Jacobians).
#include <cmath>
#include <cstdint>

#include "retro/control/command_limits.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::control {

// The reflexes' thresholds (SI). A threshold of 0 turns that reflex off (the position reflex has no off:
// its margin may be any finite value).
template <typename Scalar>
struct ReflexSettings {
  using JV = Vec<Scalar, kLimitJoints>;
  // Trip when a measured joint position is beyond q_min - margin or q_max + margin (rad). The commands
  // never leave [q_min, q_max]; the margin allows the tracking overshoot at a limit; negative trips
  // inside the limits.
  Scalar position_margin_rad = Scalar(0.01);
  // Every limit reflex trips 5 % beyond the published limit: a plan may ride at a limit (the planner's
  // bounds are the limits), and what the arm executes overshoots it by a little; more than that is the
  // arm doing what no command asked for.
  // Trip when |qd_i| > velocity_limit_fraction qd_max_i (measured).
  Scalar velocity_limit_fraction = Scalar(1.05);
  // Trip when |tau_i| > torque_limit_fraction tau_max_i (measured; needs TickInput::tau_valid).
  Scalar torque_limit_fraction = Scalar(1.05);
  // Trip when |q_i - q_cmd_i| exceeds this (rad): the measured position against the previous tick's
  // commanded one.
  Scalar tracking_error_rad = Scalar(0.05);
  // Trip when the TCP or the elbow (the origin of frame 4, the joint-4 axis) moves faster than this
  // (m/s): 1.05 x 1.7 m/s, the Panda's Cartesian translation limit (Franka's datasheet). Franka publishes
  // no Cartesian elbow limit; the same bound is used for the elbow.
  Scalar tcp_speed_mps = Scalar(1.785);
  Scalar elbow_speed_mps = Scalar(1.785);
  // Trip when the estimated external torque |r_i| exceeds collision_torque_nm_i (N m); 0 turns a joint off.
  // Franka's own default collision thresholds are 10 to 20 N m; the lower end of that range (the
  // observer's estimate on a normal throw is far below it: docs/faults.md).
  JV collision_torque_nm = (JV() << Scalar(10), Scalar(10), Scalar(10), Scalar(10), Scalar(5), Scalar(5), Scalar(5))
                               .finished();
  Scalar observer_gain_per_s = Scalar(100);  // K, 1/s: the observer's bandwidth (63 % of a step in 1/K)
};

// True when every threshold is finite and none is negative (the position margin may be). Failure: false.
template <typename Scalar>
[[nodiscard]] inline bool validate(const ReflexSettings<Scalar>& s) noexcept {
  if (!is_finite(s.position_margin_rad) || !all_finite(s.collision_torque_nm)) return false;
  const Scalar v[] = {s.velocity_limit_fraction, s.torque_limit_fraction, s.tracking_error_rad, s.tcp_speed_mps,
                      s.elbow_speed_mps, s.observer_gain_per_s};
  for (const Scalar x : v)
    if (!is_finite(x) || x < Scalar(0)) return false;
  for (int i = 0; i < kLimitJoints; ++i)
    if (s.collision_torque_nm(i) < Scalar(0)) return false;
  return s.observer_gain_per_s > Scalar(0);
}

// What tripped (ReflexMonitor::check).
enum class Reflex : std::uint8_t {
  none = 0,
  joint_position,  // a joint beyond its position limit by more than the margin
  joint_velocity,  // a joint faster than its velocity limit
  joint_torque,    // a measured torque beyond its limit
  tracking_error,  // the measured position too far from the command
  tcp_speed,       // the TCP faster than tcp_speed_mps
  elbow_speed,     // the elbow faster than elbow_speed_mps
  collision,       // the estimated external torque above its threshold
};

[[nodiscard]] constexpr const char* to_string(Reflex r) noexcept {
  switch (r) {
    case Reflex::none: return "none";
    case Reflex::joint_position: return "joint_position";
    case Reflex::joint_velocity: return "joint_velocity";
    case Reflex::joint_torque: return "joint_torque";
    case Reflex::tracking_error: return "tracking_error";
    case Reflex::tcp_speed: return "tcp_speed";
    case Reflex::elbow_speed: return "elbow_speed";
    case Reflex::collision: return "collision";
  }
  return "unknown";
}

// The largest values seen since reset() (what the sweep reports per throw).
template <typename Scalar>
struct ReflexPeaks {
  Scalar limit_overshoot_rad = Scalar(-1e9);  // max over joints and ticks of (q - q_max) and (q_min - q)
  Scalar velocity_fraction = Scalar(0);       // max |qd_i| / qd_max_i
  Scalar torque_fraction = Scalar(0);         // max |tau_i| / tau_max_i
  Scalar tracking_error_rad = Scalar(0);      // max |q_i - q_cmd_i|
  Scalar tcp_speed_mps = Scalar(0);
  Scalar elbow_speed_mps = Scalar(0);
  Scalar external_torque_fraction = Scalar(0);  // max |r_i| / collision_torque_nm_i (joints that are on)
  Scalar external_torque_nm = Scalar(0);        // max |r_i|
};

// The measured quantities of one tick (ReflexMonitor::check's input).
template <typename Scalar>
struct ReflexInput {
  Vec<Scalar, kLimitJoints> q = Vec<Scalar, kLimitJoints>::Zero();      // rad, measured
  Vec<Scalar, kLimitJoints> qd = Vec<Scalar, kLimitJoints>::Zero();     // rad/s, measured
  Vec<Scalar, kLimitJoints> tau = Vec<Scalar, kLimitJoints>::Zero();    // N m, measured total joint torque
  bool tau_valid = false;                                               // the arm measures torque
  Vec<Scalar, kLimitJoints> q_cmd = Vec<Scalar, kLimitJoints>::Zero();  // rad, the command being followed
};

// The monitor owns its own model workspace (ArmDataT), so that it shares no scratch with the controller.
template <typename Scalar, typename ArmModelT, typename ArmDataT>
class ReflexMonitor {
 public:
  using JV = Vec<Scalar, kLimitJoints>;
  using JM = Mat<Scalar, kLimitJoints, kLimitJoints>;

  // Forget the observer state and the peaks (the next check() starts the observer). Never fails.
  void reset() noexcept {
    started_ = false;
    integral_.setZero();
    residual_.setZero();
    peaks_ = ReflexPeaks<Scalar>{};
    joint_ = -1;
  }

  // One tick: update the peaks and the observer, and return the first reflex over its threshold (in the
  // order of the Reflex enum), or none. Non-finite input: returns none and changes nothing (the
  // controller's input checks own that case). dt: the control period (s, > 0).
  [[nodiscard]] Reflex check(const ArmModelT& model, const CommandLimits<Scalar>& limits, const ReflexSettings<Scalar>& s,
                             Scalar dt, const ReflexInput<Scalar>& in) noexcept {
    if (!all_finite(in.q) || !all_finite(in.qd) || !all_finite(in.q_cmd) || (in.tau_valid && !all_finite(in.tau)))
      return Reflex::none;
    Reflex hit = Reflex::none;
    auto trip = [&](Reflex r, int joint) {
      if (hit == Reflex::none) {
        hit = r;
        joint_ = joint;
      }
    };
    for (int i = 0; i < kLimitJoints; ++i) {
      const Scalar over = in.q(i) - limits.q_max(i) > limits.q_min(i) - in.q(i) ? in.q(i) - limits.q_max(i)
                                                                                 : limits.q_min(i) - in.q(i);
      if (over > peaks_.limit_overshoot_rad) peaks_.limit_overshoot_rad = over;
      if (over > s.position_margin_rad) trip(Reflex::joint_position, i);
    }
    for (int i = 0; i < kLimitJoints; ++i) {
      const Scalar f = std::abs(in.qd(i)) / limits.qd_max(i);
      if (f > peaks_.velocity_fraction) peaks_.velocity_fraction = f;
      if (s.velocity_limit_fraction > Scalar(0) && f > s.velocity_limit_fraction) trip(Reflex::joint_velocity, i);
    }
    if (in.tau_valid) {
      for (int i = 0; i < kLimitJoints; ++i) {
        const Scalar f = std::abs(in.tau(i)) / limits.tau_max(i);
        if (f > peaks_.torque_fraction) peaks_.torque_fraction = f;
        if (s.torque_limit_fraction > Scalar(0) && f > s.torque_limit_fraction) trip(Reflex::joint_torque, i);
      }
    }
    for (int i = 0; i < kLimitJoints; ++i) {
      const Scalar e = std::abs(in.q(i) - in.q_cmd(i));
      if (e > peaks_.tracking_error_rad) peaks_.tracking_error_rad = e;
      if (s.tracking_error_rad > Scalar(0) && e > s.tracking_error_rad) trip(Reflex::tracking_error, i);
    }
    // Cartesian speeds: the TCP's and the elbow's linear velocity J qd (one forward-kinematics pass).
    Mat<Scalar, 3, kLimitJoints> jp;
    if (tcp_position_jacobian(model, data_, in.q, jp) == model::ModelStatus::ok) {
      const Scalar v_tcp = (jp * in.qd).norm();
      if (v_tcp > peaks_.tcp_speed_mps) peaks_.tcp_speed_mps = v_tcp;
      if (s.tcp_speed_mps > Scalar(0) && v_tcp > s.tcp_speed_mps) trip(Reflex::tcp_speed, -1);
      if (point_jacobian(model, data_, kElbowFrame, Vec3<Scalar>::Zero(), jp) == model::ModelStatus::ok) {
        const Scalar v_elbow = (jp * in.qd).norm();
        if (v_elbow > peaks_.elbow_speed_mps) peaks_.elbow_speed_mps = v_elbow;
        if (s.elbow_speed_mps > Scalar(0) && v_elbow > s.elbow_speed_mps) trip(Reflex::elbow_speed, -1);
      }
    }
    if (in.tau_valid && observe(model, s, dt, in)) {
      for (int i = 0; i < kLimitJoints; ++i) {
        const Scalar r = std::abs(residual_(i));
        if (r > peaks_.external_torque_nm) peaks_.external_torque_nm = r;
        if (s.collision_torque_nm(i) > Scalar(0)) {
          const Scalar f = r / s.collision_torque_nm(i);
          if (f > peaks_.external_torque_fraction) peaks_.external_torque_fraction = f;
          if (f > Scalar(1)) trip(Reflex::collision, i);
        }
      }
    }
    return hit;
  }

  [[nodiscard]] const ReflexPeaks<Scalar>& peaks() const noexcept { return peaks_; }
  [[nodiscard]] const JV& external_torque() const noexcept { return residual_; }  // N m, the observer's estimate
  [[nodiscard]] int tripped_joint() const noexcept { return joint_; }  // the joint of the first trip (-1: none/Cartesian)

 private:
  static constexpr int kElbowFrame = 4;  // frame 4: its origin lies on the joint-4 (elbow) axis

  // One observer step (trapezoidal in the torques and in dM qd). False when the model failed (then the
  // observer state is left as it was).
  [[nodiscard]] bool observe(const ArmModelT& model, const ReflexSettings<Scalar>& s, Scalar dt,
                             const ReflexInput<Scalar>& in) noexcept {
    JM m;
    JV cg, tf;
    if (crba(model, data_, in.q, m) != model::ModelStatus::ok) return false;
    if (rnea(model, data_, in.q, in.qd, JV::Zero(), cg) != model::ModelStatus::ok) return false;  // C qd + g
    if (friction_torque(model, in.qd, tf) != model::ModelStatus::ok) return false;
    const JV f = in.tau - cg - tf;  // what drives M qdd besides tau_ext
    const JV p = m * in.qd;
    if (!started_) {
      integral_ = p;
      residual_.setZero();
      started_ = true;
    } else {
      integral_ += Scalar(0.5) * dt * (f + f_prev_) + dt * residual_ + (m - m_prev_) * (Scalar(0.5) * (in.qd + qd_prev_));
      residual_ = s.observer_gain_per_s * (p - integral_);
    }
    f_prev_ = f;
    m_prev_ = m;
    qd_prev_ = in.qd;
    if (all_finite(residual_) && all_finite(integral_)) return true;
    started_ = false;  // restart from the next sample rather than carry a NaN
    residual_.setZero();
    return false;
  }

  ArmDataT data_{};
  ReflexPeaks<Scalar> peaks_{};
  JV integral_ = JV::Zero();
  JV residual_ = JV::Zero();
  JV f_prev_ = JV::Zero();
  JV qd_prev_ = JV::Zero();
  JM m_prev_ = JM::Identity();
  bool started_ = false;
  int joint_ = -1;
};

}  // namespace retro::control
