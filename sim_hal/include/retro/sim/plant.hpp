#pragma once
// The arm-and-ball plant: Panda rigid-body dynamics (retro::model ABA) with Gaz friction, torque
// saturation and a first-order actuator lag, plus the ball as a point mass with quadratic drag, all
// integrated together by SUNDIALS CVODE (BDF, dense direct linear solver). The command is held constant
// between set_command() calls (zero-order hold); position/velocity drive loops run at their own rate.
// Events (catch, ball on the floor, joint limits, link spheres near floor/base) are found by CVODE root
// finding and time-stamped to the solver tolerance. See docs/plant.md.
//
// State vector y (20): q (7, rad), qd (7, rad/s), ball position (3, m), ball velocity (3, m/s). The
// actuator lag is solved in closed form over each segment of constant demand (not a CVODE state).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "retro/hal/arm.hpp"
#include "retro/sim/ball_throw.hpp"
#include "retro/sim/plant_config.hpp"

namespace retro::sim {

enum class PlantStatus : std::uint8_t {
  ok = 0,
  invalid_argument,      // bad config, NaN/inf input, time going backwards
  not_initialized,       // advance_to() before a successful reset()
  failed,                // an earlier CVODE failure stopped the plant; reset() to continue
  too_much_work,         // CV_TOO_MUCH_WORK: max_steps_per_call steps without reaching the stop time
  too_much_accuracy,     // CV_TOO_MUCH_ACC: the tolerances cannot be met in double precision
  error_test_failure,    // CV_ERR_FAILURE: repeated local error test failures (or |h| = hmin)
  convergence_failure,   // CV_CONV_FAILURE: repeated Newton convergence failures
  rhs_failure,           // the right-hand side produced NaN/inf (CV_*RHSFUNC*)
  solver_failure,        // any other CVODE/linear-solver failure
};

[[nodiscard]] constexpr const char* to_string(PlantStatus s) noexcept {
  switch (s) {
    case PlantStatus::ok: return "ok";
    case PlantStatus::invalid_argument: return "invalid_argument";
    case PlantStatus::not_initialized: return "not_initialized";
    case PlantStatus::failed: return "failed";
    case PlantStatus::too_much_work: return "too_much_work";
    case PlantStatus::too_much_accuracy: return "too_much_accuracy";
    case PlantStatus::error_test_failure: return "error_test_failure";
    case PlantStatus::convergence_failure: return "convergence_failure";
    case PlantStatus::rhs_failure: return "rhs_failure";
    case PlantStatus::solver_failure: return "solver_failure";
  }
  return "unknown";
}

enum class EventKind : std::uint8_t {
  ball_caught = 0,       // ball centre entered the catch sphere slower than the speed limit
  ball_catch_too_fast,   // entered the catch sphere faster than the limit (it keeps flying)
  ball_floor,            // ball touched the floor (it stops there)
  joint_lower_limit,     // joint `index` passed below q_min
  joint_upper_limit,     // joint `index` passed above q_max
  link_floor,            // link sphere `index` came within link_margin_m of the floor
  link_base,             // link sphere `index` came within link_margin_m of the base cylinder
};

[[nodiscard]] constexpr const char* to_string(EventKind k) noexcept {
  switch (k) {
    case EventKind::ball_caught: return "ball_caught";
    case EventKind::ball_catch_too_fast: return "ball_catch_too_fast";
    case EventKind::ball_floor: return "ball_floor";
    case EventKind::joint_lower_limit: return "joint_lower_limit";
    case EventKind::joint_upper_limit: return "joint_upper_limit";
    case EventKind::link_floor: return "link_floor";
    case EventKind::link_base: return "link_base";
  }
  return "unknown";
}

struct PlantEvent {
  EventKind kind = EventKind::ball_floor;
  double time_s = 0.0;  // root time found by CVODE (or the reset time when already violated there)
  int index = -1;       // joint or link-sphere index; -1 for ball events
  double value = 0.0;   // ball events: speed of the ball relative to the TCP, m/s
};

enum class BallPhase : std::uint8_t {
  none = 0,  // no throw scheduled
  held,      // scheduled, before release (sits at the release point, not integrated, not visible)
  flying,
  caught,    // rides with the TCP
  landed,    // on the floor, at rest
};

[[nodiscard]] constexpr const char* to_string(BallPhase p) noexcept {
  switch (p) {
    case BallPhase::none: return "none";
    case BallPhase::held: return "held";
    case BallPhase::flying: return "flying";
    case BallPhase::caught: return "caught";
    case BallPhase::landed: return "landed";
  }
  return "unknown";
}

// What drives the joints (the drive's operating mode as the plant sees it).
enum class DriveMode : std::uint8_t {
  braked = 0,   // brakes engaged: the arm is clamped where it is (qd = 0, not integrated)
  torque,
  position,
  velocity,
  quick_stop,   // velocity loop towards zero velocity
};

struct PlantState {
  double time_s = 0.0;
  JointVector q = JointVector::Zero();        // rad
  JointVector qd = JointVector::Zero();       // rad/s
  JointVector tau_act = JointVector::Zero();  // actuator torque (after saturation and lag), N m
  JointVector tau_demand = JointVector::Zero();  // drive torque demand being held, N m
  Eigen::Vector3d ball_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d ball_velocity_mps = Eigen::Vector3d::Zero();
  BallPhase ball_phase = BallPhase::none;
  Eigen::Vector3d tcp_position_m = Eigen::Vector3d::Zero();
};

struct PlantStats {
  long steps = 0;          // CVODE internal steps since reset
  long rhs_evaluations = 0;
  long jacobian_evaluations = 0;
  long root_evaluations = 0;
  long reinitialisations = 0;
};

class Plant {
 public:
  explicit Plant(const PlantConfig& config = {});
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  // Empty when the configuration given to the constructor is valid (else reset() fails with it).
  [[nodiscard]] const std::string& config_error() const noexcept;
  [[nodiscard]] const PlantConfig& config() const noexcept;

  // Restart at time_s with the arm at (q, qd) and actuator torque tau_act; the drive is braked until
  // set_drive_mode(). Clears events and statistics, removes the throw. invalid_argument on a bad config
  // or non-finite input; solver_failure if CVODE cannot be created.
  PlantStatus reset(const JointVector& q, const JointVector& qd, const JointVector& tau_act, double time_s = 0.0);

  // Schedule a throw (replaces any previous one). invalid_argument on non-finite values or a release
  // time before the current time.
  PlantStatus set_throw(const BallThrow& ball_throw);

  // Drive mode and held command (rad, rad/s or N m). Takes effect from the current time. invalid_argument
  // on non-finite values (nothing changes). Switching into position mode starts the interpolation at
  // the current q.
  PlantStatus set_drive_mode(DriveMode mode);
  PlantStatus set_command(const JointVector& value);

  // Disturbances (what the fault campaign injects; none by default), from the current time on:
  // a force (N, base frame) at a point fixed in frame `link` (0..9: base, links 1..7, hand, TCP; m, in
  // that frame), acting on the links as J^T F (force zero: none); and the TCP payload's mass (kg; the
  // model's is 0.1 kg), which changes M, C and g. invalid_argument on a bad link or non-finite value.
  PlantStatus set_external_force(int link, const Eigen::Vector3d& point_in_link_m, const Eigen::Vector3d& force_n);
  PlantStatus set_payload_mass(double mass_kg);

  // Integrate to t_end_s (>= time). Stops early only on a CVODE failure: the status names it, message()
  // explains, and the plant stays at the last good state and refuses to advance until reset().
  PlantStatus advance_to(double t_end_s);

  [[nodiscard]] double time_s() const noexcept;
  [[nodiscard]] DriveMode drive_mode() const noexcept;
  [[nodiscard]] const PlantState& state() const noexcept;
  [[nodiscard]] const std::vector<PlantEvent>& events() const noexcept;  // since reset, in time order
  [[nodiscard]] const PlantStats& stats() const noexcept;
  [[nodiscard]] const std::string& message() const noexcept;  // last failure, empty if none
  [[nodiscard]] int link_sphere_count() const noexcept;

  // Model helpers (the same model the plant integrates), for controllers and tests.
  [[nodiscard]] JointVector gravity_torque(const JointVector& q) const;
  [[nodiscard]] JointVector joint_min() const;   // q_min, rad
  [[nodiscard]] JointVector joint_max() const;   // q_max, rad
  [[nodiscard]] JointVector torque_max() const;  // tau_max, N m
  [[nodiscard]] Eigen::Vector3d tcp_position(const JointVector& q) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace retro::sim
