#pragma once
// One throw of the ball, and the generator of randomized throws aimed into the reachable workspace.
// The distribution is documented in docs/scenarios.md ("Throw distribution").
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "retro/belief/ball_dynamics.hpp"
#include "retro/sim/plant_config.hpp"

namespace retro::sim {

class SimRandom;

// Spin-free throw: the ball leaves the thrower's hand at release_time_s (simulation time, s) at
// position_m (base frame) with velocity_mps. Before release the ball is held (not integrated, not seen
// by the camera).
struct BallThrow {
  double release_time_s = 0.1;
  Eigen::Vector3d position_m{3.0, 0.0, 1.2};
  Eigen::Vector3d velocity_mps{-4.0, 0.0, 3.0};
  // Informative (not used by the plant): where the generator aimed and the planned flight time.
  Eigen::Vector3d target_m{0.5, 0.0, 0.5};
  double flight_time_s = 0.0;  // 0: unknown (hand-written throw)
};

// Release point uniform in the box [release_min_m, release_max_m]; aim point uniform in the box
// [target_min_m, target_max_m] (inside the Panda's reach, in front of the robot); flight time uniform in
// [flight_time_min_s, flight_time_max_s]. The release velocity is the one that carries the ball from
// the release point to the aim point in the flight time: closed form without drag, refined by a
// shooting iteration on the drag model (RK4, 1 ms) when compensate_drag.
struct ThrowDistribution {
  Eigen::Vector3d release_min_m{2.5, -0.6, 1.0};
  Eigen::Vector3d release_max_m{3.5, 0.6, 1.6};
  Eigen::Vector3d target_min_m{0.35, -0.30, 0.35};
  Eigen::Vector3d target_max_m{0.65, 0.30, 0.75};
  double flight_time_min_s = 0.7;
  double flight_time_max_s = 1.1;
  double release_time_s = 0.1;
  bool compensate_drag = true;
};

// Empty when valid, else a message naming the field (min > max, non-finite, flight time <= 0).
[[nodiscard]] std::string validate_distribution(const ThrowDistribution& d);

// Draws one throw from `rng` (7 uniform draws in a fixed order: release xyz, target xyz, flight time).
// Precondition: validate_distribution(d) is empty (otherwise the result is the default throw).
[[nodiscard]] BallThrow sample_throw(const ThrowDistribution& d, const BallConfig& ball, SimRandom& rng);

// Position of the ball `t_s` after release, integrated with RK4 at step dt_s (host-side helper used by
// the generator; tests use their own references).
[[nodiscard]] Eigen::Vector3d ballistic_position(const BallConfig& ball, const Eigen::Vector3d& p0,
                                                 const Eigen::Vector3d& v0, double t_s, double dt_s);

// The reference throw (`retro sim` without a scenario, the fault campaign, the determinism pin): released at
// t = 0.1 s from (3, 0.1, 1.3) m, aimed without drag at (0.5, 0, 0.55) m in 0.9 s (drag makes it fall a
// few cm short, which the belief sees). Never fails.
[[nodiscard]] BallThrow reference_catch_throw();

// The belief's ball model for the plant's ball (the same mass, radius, drag and gravity), so that the
// controller predicts with the physics the plant integrates. Never fails.
[[nodiscard]] belief::BallParams<double> belief_ball_params(const BallConfig& ball);

}  // namespace retro::sim
