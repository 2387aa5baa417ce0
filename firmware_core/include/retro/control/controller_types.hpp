#pragma once
// Vocabulary of the catching controller: its states, the planning methods, fault reasons, settings,
// and the per-tick input/output records (docs/controller.md).
#include <cstdint>

#include "retro/belief/observation.hpp"
#include "retro/control/command_limits.hpp"
#include "retro/control/joint_tracking.hpp"
#include "retro/control/reflexes.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::control {

// The explicit states of the state machine (docs/controller.md has the transition table).
enum class ControllerState : std::uint8_t {
  idle = 0,    // holding the home pose, waiting for the ball
  tracking,    // the belief is initialising / not yet good enough to plan
  planning,    // first DDP solve, in bounded slices (the arm holds)
  executing,   // following the plan at 1 kHz (DDP feedback + inner tracking law)
  adjusting,   // this tick updated the plan (RETRO adjustment, re-solve swap or warm iteration)
  catching,    // inside the catch window around the intercept time
  retreating,  // back to the home pose after the catch window
  finished,    // retreat done: the executor may stop
  safe_stop,   // a fault happened: hold / quick stop, stays here until reset()
};

[[nodiscard]] constexpr const char* to_string(ControllerState s) noexcept {
  switch (s) {
    case ControllerState::idle: return "idle";
    case ControllerState::tracking: return "tracking";
    case ControllerState::planning: return "planning";
    case ControllerState::executing: return "executing";
    case ControllerState::adjusting: return "adjusting";
    case ControllerState::catching: return "catching";
    case ControllerState::retreating: return "retreating";
    case ControllerState::finished: return "finished";
    case ControllerState::safe_stop: return "safe_stop";
  }
  return "unknown";
}

// The planning methods, all behind the same controller.
enum class Method : std::uint8_t {
  oracle = 0,         // plans once toward the TRUE final intercept (given by the simulator), never re-plans
  multi_run_ddp,      // the paper's baseline: a cold DDP re-solve whenever KL > lambda
  warm_start_mpc,     // receding horizon: a few warm-started DDP iterations at every observation
  retro_paper,        // RETRO, the paper's desirability form, triggered by KL > lambda
  retro_sensitivity,  // RETRO, first-order sensitivity form, triggered by KL > lambda
};

[[nodiscard]] constexpr const char* to_string(Method m) noexcept {
  switch (m) {
    case Method::oracle: return "oracle";
    case Method::multi_run_ddp: return "multi_run_ddp";
    case Method::warm_start_mpc: return "warm_start_mpc";
    case Method::retro_paper: return "retro_paper";
    case Method::retro_sensitivity: return "retro_sensitivity";
  }
  return "unknown";
}

enum class FaultReason : std::uint8_t {
  none = 0,
  non_finite_joint_state,  // q or qd NaN/inf
  stale_joint_state,       // the arm reported stale data, or its stamp did not advance for joint_stale_s
  arm_fault,               // the arm reported a fault / not enabled
  stale_ball_sensor,       // no camera frame for ball_stale_s while the ball matters, or a sensor error
  solver_failure,          // the planner returned no usable plan
  plan_invalid,            // a plan with NaN or a bad time base reached execution
  invalid_settings,        // the settings failed validate_settings()
  tracking_law_failure,    // the inner law produced a non-finite torque
  joint_state_jump,        // a joint moved further between two samples than the arm can (encoder jump)
  // reflexes on the measured state (reflexes.hpp, ControllerSettings::reflexes)
  joint_position_limit,    // a measured joint position beyond its limit by more than the margin
  joint_velocity_limit,    // a measured joint velocity beyond velocity_limit_fraction of its limit
  joint_torque_limit,      // a measured joint torque beyond torque_limit_fraction of its limit
  tracking_error,          // the measured position further from the command than tracking_error_rad
  tcp_speed_limit,         // the TCP faster than tcp_speed_mps
  elbow_speed_limit,       // the elbow faster than elbow_speed_mps
  collision,               // the momentum observer's external torque above collision_torque_nm
};

[[nodiscard]] constexpr const char* to_string(FaultReason r) noexcept {
  switch (r) {
    case FaultReason::none: return "none";
    case FaultReason::non_finite_joint_state: return "non_finite_joint_state";
    case FaultReason::stale_joint_state: return "stale_joint_state";
    case FaultReason::arm_fault: return "arm_fault";
    case FaultReason::stale_ball_sensor: return "stale_ball_sensor";
    case FaultReason::solver_failure: return "solver_failure";
    case FaultReason::plan_invalid: return "plan_invalid";
    case FaultReason::invalid_settings: return "invalid_settings";
    case FaultReason::tracking_law_failure: return "tracking_law_failure";
    case FaultReason::joint_state_jump: return "joint_state_jump";
    case FaultReason::joint_position_limit: return "joint_position_limit";
    case FaultReason::joint_velocity_limit: return "joint_velocity_limit";
    case FaultReason::joint_torque_limit: return "joint_torque_limit";
    case FaultReason::tracking_error: return "tracking_error";
    case FaultReason::tcp_speed_limit: return "tcp_speed_limit";
    case FaultReason::elbow_speed_limit: return "elbow_speed_limit";
    case FaultReason::collision: return "collision";
  }
  return "unknown";
}

// The interface the command goes out on.
enum class CommandInterface : std::uint8_t {
  position = 0,  // joint positions; the drive closes its own loop
  torque,        // total joint torques from the computed-torque inner law (hal torque convention)
};

template <typename Scalar>
struct ControllerSettings {
  Method method = Method::retro_sensitivity;
  // torque by default: the Panda's own 1 kHz interface (FCI) is torque, and the computed-torque law
  // cancels the inertia that a drive position loop (no inertia feedforward) lags behind, so the hand
  // misses by less (the comparison and its command: docs/controller.md).
  CommandInterface command_interface = CommandInterface::torque;
  Scalar control_period_s = Scalar(0.001);  // s, the 1 kHz tick
  Vec<Scalar, 7> q_home = (Vec<Scalar, 7>() << Scalar(0), Scalar(-0.785398), Scalar(0), Scalar(-2.356194), Scalar(0),
                           Scalar(1.570796), Scalar(0.785398))
                              .finished();  // rad, the Panda's "ready" pose
  CommandLimits<Scalar> limits = panda_command_limits<Scalar>();
  TrackingGains<Scalar> tracking{};
  // Bandwidth w of the commanded state's convergence to a joint reference (hold, retreat, a velocity or
  // torque plan; joint_request.hpp): critically damped, qdd = qdd_ref + w^2 e + 2 w e'. Equal to the
  // torque interface's inner law (kp = 400 = 20^2), so the commanded state never asks the arm for a
  // faster motion than the inner law follows.
  Scalar reference_bandwidth_rad_s = Scalar(20);
  // Torque interface: the change of the commanded acceleration is scaled so that M(q) x its rate stays
  // within this share of dtau_max, what the torque rate limit can follow (joint_request.hpp,
  // scale_for_torque_rate); 0 turns it off.
  Scalar torque_rate_jerk_share = Scalar(0.5);

  // belief and planning
  int min_fused_observations = 3;       // fused camera frames (after the track started) before the first plan
  // lambda: adjust / re-plan when max_t KL_t exceeds it (nats); 0.594 from `retro tune` (see catch_problem.hpp)
  Scalar kl_threshold = Scalar(0.594);
  int plan_iterations_per_tick = 2;     // DDP backward+forward passes per 1 kHz tick (time slicing)
  int plan_max_ticks = 60;              // planning ticks before the plan starts (the plan starts this far ahead)
  int warm_iterations = 2;              // warm_start_mpc: DDP iterations per observation (and per re-linearisation)
  // retro_sensitivity: re-linearise (a warm re-plan of warm_iterations iterations from the adjusted plan's
  // state) after an adjustment whose step the planner had to shorten (DdpCatchPlanner::linearisation_stale).
  bool retro_relinearise = true;
  Scalar min_horizon_s = Scalar(0.08);  // s: below this before the intercept, no more re-planning
  Scalar catch_window_s = Scalar(0.15); // s: catching state from t_intercept - window to t_intercept + window
  Scalar retreat_duration_s = Scalar(1.0);  // s: smooth return to q_home (at least: stretched to 90 % of the limits)
  Scalar give_up_after_s = Scalar(3.0);     // s after the track started without a plan: back to idle

  // faults
  Scalar joint_stale_s = Scalar(0.005);  // s: joint stamp not advancing for this long -> safe stop
  Scalar ball_stale_s = Scalar(0.2);     // s: no camera frame for this long while planning/executing
  // Encoder plausibility: between two samples a joint may move at most
  //   joint_jump_rad + max_joint_speed_rad_s * (stamp difference);
  // more is an encoder jump or a corrupted frame, not motion. 3 rad/s is above the Panda's fastest joint
  // (2.61 rad/s); 0.01 rad is ~4 ticks of that speed, so sensor noise and a late sample never trip it.
  Scalar joint_jump_rad = Scalar(0.01);
  Scalar max_joint_speed_rad_s = Scalar(3.0);
  // Reflexes on the measured joint state and torque (reflexes.hpp): each trips a safe stop with its
  // own FaultReason; while none trips they change no command.
  ReflexSettings<Scalar> reflexes{};
};

// Empty-string-free validation (firmware): true when every setting is usable.
template <typename Scalar>
[[nodiscard]] inline bool validate_settings(const ControllerSettings<Scalar>& s) noexcept {
  if (!validate(s.limits) || !validate(s.reflexes)) return false;
  if (!(s.control_period_s > Scalar(0)) || !is_finite(s.control_period_s)) return false;
  if (!all_finite(s.q_home) || !all_finite(s.tracking.kp) || !all_finite(s.tracking.kd)) return false;
  if (!is_finite(s.reference_bandwidth_rad_s) || !(s.reference_bandwidth_rad_s > Scalar(0))) return false;
  if (!is_finite(s.torque_rate_jerk_share) || s.torque_rate_jerk_share < Scalar(0)) return false;
  for (int i = 0; i < 7; ++i)
    if (!(s.q_home(i) > s.limits.q_min(i)) || !(s.q_home(i) < s.limits.q_max(i))) return false;
  if (s.min_fused_observations < 1 || s.plan_iterations_per_tick < 1 || s.plan_max_ticks < 1 ||
      s.warm_iterations < 1)
    return false;
  const Scalar times[] = {s.kl_threshold,   s.min_horizon_s,   s.catch_window_s, s.retreat_duration_s,
                          s.give_up_after_s, s.joint_stale_s, s.ball_stale_s, s.joint_jump_rad,
                          s.max_joint_speed_rad_s};
  for (const Scalar t : times)
    if (!is_finite(t) || t < Scalar(0)) return false;
  return s.retreat_duration_s > Scalar(0);
}

inline constexpr int kMaxObservationsPerTick = 8;

// What the glue (ControllerTask) gives the controller every tick.
template <typename Scalar>
struct TickInput {
  Scalar now_s = Scalar(0);                       // s, the tick's nominal time on the controller clock
  Vec<Scalar, 7> q = Vec<Scalar, 7>::Zero();      // rad, measured
  Vec<Scalar, 7> qd = Vec<Scalar, 7>::Zero();     // rad/s, measured
  Scalar joint_stamp_s = Scalar(0);               // s, when q/qd were sampled
  Vec<Scalar, 7> tau = Vec<Scalar, 7>::Zero();    // N m, measured total joint torque (hal convention)
  bool tau_valid = false;                         // tau holds a measurement (torque reflex, collision observer)
  bool joint_ok = true;                           // the arm read succeeded and is not stale
  bool arm_fault = false;                         // an axis faulted or the arm left `enabled`
  bool ball_sensor_error = false;                 // the camera read failed (io_error/stale)
  int observation_count = 0;                      // valid entries in observations[]
  belief::Observation<Scalar> observations[kMaxObservationsPerTick]{};
};

// What the controller asks for.
template <typename Scalar>
struct TickOutput {
  CommandInterface interface = CommandInterface::position;
  Vec<Scalar, 7> value = Vec<Scalar, 7>::Zero();  // rad (position) or N m (torque), admissible and finite
  Vec<Scalar, 7> q_cmd = Vec<Scalar, 7>::Zero();  // rad, the commanded (reference) joint position
  Vec<Scalar, 7> qd_cmd = Vec<Scalar, 7>::Zero(); // rad/s
  ControllerState state = ControllerState::idle;
  FaultReason fault = FaultReason::none;
  bool request_quick_stop = false;  // true from the tick a fault happened on
  bool finished = false;
  bool limit_active = false;        // a command limit clamped this tick
};

}  // namespace retro::control
