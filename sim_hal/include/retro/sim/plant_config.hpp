#pragma once
// Parameters of the simulated plant: the ball, the joint actuators (drives), the CVODE integrator and
// the event (root-finding) geometry. Plain aggregates with documented SI defaults; Plant validates them
// (validate_config) and refuses to run on a bad value. See docs/plant.md.
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "retro/hal/arm.hpp"

namespace retro::sim {

using JointVector = retro::hal::JointVector;

// The ball: a point mass with gravity and quadratic drag. Defaults: a tennis ball.
struct BallConfig {
  double mass_kg = 0.057;
  double radius_m = 0.033;
  double drag_coefficient = 0.5;   // C_d (dimensionless); 0 disables drag
  double air_density_kgpm3 = 1.2;  // rho, kg/m^3
  Eigen::Vector3d gravity_mps2{0.0, 0.0, -9.81};
  // Drag acceleration = -k |v| v with k = 0.5 rho C_d (pi r^2) / m, 1/m.
  [[nodiscard]] double drag_constant_per_m() const noexcept;
};

// The joint drives. Every mode ends in a torque demand that is saturated at +-tau_max and passed
// through a first-order lag (time constant torque_lag_s) to the actuator torque that drives the links.
//   torque mode:   demand = command (held constant over the control period: zero-order hold)
//   position mode: demand = Kp (q_ref - q) + Kd (qd_ref - qd) [+ g(q)], recomputed at drive_rate_hz from
//                  the state at that instant (a discrete PD loop inside the drive); q_ref interpolates
//                  linearly from the previous to the current command over one control period and
//                  qd_ref is that slope (what CSP drives do).
//   velocity mode: demand = Kv (qd_ref - qd) [+ g(q)], at drive_rate_hz.
//   quick stop:    velocity mode with qd_ref = 0.
struct ActuatorConfig {
  double torque_lag_s = 0.0005;      // first-order lag time constant, s (> 0)
  double drive_rate_hz = 4000.0;     // rate of the drive-internal position/velocity loop, Hz
  double command_period_s = 0.001;   // position-mode interpolation span (the control period), s
  JointVector position_kp = (JointVector() << 600, 600, 600, 600, 250, 150, 50).finished();  // N m/rad
  JointVector position_kd = (JointVector() << 50, 50, 50, 50, 30, 25, 15).finished();        // N m s/rad
  JointVector velocity_kv = (JointVector() << 50, 50, 50, 50, 30, 25, 15).finished();        // N m s/rad
  bool drive_gravity_feedforward = true;  // position/velocity modes add the model's g(q)
  bool friction_enabled = true;           // Gaz friction of the model acts on the joints
  bool saturate_torque = true;            // clamp the demand at +-tau_max of the model
};

enum class JacobianKind : std::uint8_t {
  difference_quotient = 0,  // SUNDIALS' internal dense difference-quotient Jacobian
  analytic = 1,             // block Jacobian from retro::model::aba_derivatives (+ friction slope)
};

struct IntegratorConfig {
  // Defaults chosen with tests/bench/sim for about one CVODE step per 1 ms control period with sensor
  // noise in the loop, against a tight-tolerance reference (the accuracy and its command: docs/plant.md).
  double relative_tolerance = 1e-5;
  double absolute_tolerance = 1e-7;           // on positions: q (rad) and ball position (m)
  double absolute_tolerance_velocity = 1e-5;  // on velocities: qd (rad/s) and ball velocity (m/s)
  // The ball's states get their own, tighter relative tolerance (they are smooth, so it costs little;
  // with the arm's rtol the ball's global error after 1 s reached ~1 mm). The ball uses
  // min(ball_relative_tolerance, relative_tolerance); 0: relative_tolerance.
  double ball_relative_tolerance = 1e-8;
  long max_steps_per_call = 20000;   // CVODE mxstep between two stop times
  // Largest internal step, s (0: no limit). Root finding only sees sign changes between steps, so this
  // bounds what an event can hide: a ball crossing the 2 x 0.04 m catch sphere at up to 80 m/s.
  double max_step_s = 0.001;
  JacobianKind jacobian = JacobianKind::difference_quotient;
  // Newton iteration matrix I - gamma J: refactor when gamma changed by more than this fraction, and at
  // least every newton_matrix_frequency steps (CVODE's defaults; docs/plant.md).
  double newton_matrix_max_delta_gamma = 0.3;
  long newton_matrix_frequency = 20;
};

// Geometry of the events found by CVODE root finding (docs/plant.md, "Events").
struct EventConfig {
  double catch_radius_m = 0.04;                // ball centre within this distance of the TCP
  // Faster than this relative to the hand: ball_catch_too_fast (bounces off). 5 m/s: a thrown ball
  // arrives at 5.3 to 6.5 m/s (the throw distribution; a hand held still sees a median 5.9 m/s), so a
  // catch needs the hand to move with the ball; docs/plant.md.
  double catch_max_relative_speed_mps = 5.0;
  Eigen::Vector3d catch_offset_m{0.0, 0.0, 0.0};  // catch point in the TCP frame, m
  double floor_height_m = 0.0;                 // z of the floor in the base frame
  double link_margin_m = 0.01;                 // link spheres within this distance trigger an event
  // The robot base as a vertical cylinder around the base z axis: radius and top height.
  double base_radius_m = 0.12;
  double base_height_m = 0.20;
  int base_check_first_link = 3;  // spheres on links >= this are checked against the base
};

struct PlantConfig {
  BallConfig ball;
  ActuatorConfig actuator;
  IntegratorConfig integrator;
  EventConfig events;
};

// Empty string when the configuration is valid; otherwise a message naming the first bad field.
[[nodiscard]] std::string validate_config(const PlantConfig& config);

}  // namespace retro::sim
