#pragma once
// The lockstep simulation: owns the plant, the simulated arm, ball camera, clock and the run's one
// random generator, and steps a retro::hal::PeriodicTask and the plant in turn at the control period.
//
// One control period k (t_k = k * period):
//   1. arm.sample(t_k), camera.deliver(t_k)            (sensors see the plant at t_k)
//   2. outcome = task.tick(t_k)                         (the task reads/writes through the HAL)
//   3. trace row for t_k (state at t_k, the command the task wrote in this tick)
//   4. plant advances to t_{k+1} under the held command, stopping at each camera exposure inside
//      (t_k, t_{k+1}] to capture the frame; the clock moves to t_{k+1}
//   5. stop on: task finished/safe-stopped, a stop event (catch, ball on the floor), the duration, or a
//      plant failure (then task.on_abort(), the arm faults, the result names the CVODE failure).
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "retro/hal/periodic_task.hpp"
#include "retro/sim/ball_throw.hpp"
#include "retro/sim/lockstep_clock.hpp"
#include "retro/sim/plant.hpp"
#include "retro/sim/sim_arm.hpp"
#include "retro/sim/sim_ball_sensor.hpp"
#include "retro/sim/sim_random.hpp"

namespace retro::sim {

struct SimConfig {
  PlantConfig plant;
  JointSensorConfig joints;
  CameraConfig camera;
  std::uint64_t seed = 1;
  retro::hal::Nanoseconds control_period = 1'000'000;  // 1 kHz
};

// The controller's state for the trace: a code and a name, supplied by the caller (the task).
struct ControllerState {
  int code = 0;
  std::string name;
};

struct RunOptions {
  double duration_s = 3.0;        // simulated time limit
  std::string trace_path;         // CSV file; empty: no trace. Written to <path>.tmp, renamed at the end.
  std::function<ControllerState()> controller_state;  // optional, called once per trace row
  bool stop_on_catch = true;
  bool stop_on_ball_floor = true;
  bool stop_on_link_collision = false;
  bool stop_on_joint_limit = false;
  int trace_every = 1;            // write every n-th control period
};

enum class RunStatus : std::uint8_t {
  time_limit = 0,     // ran for duration_s
  task_finished,      // tick() returned finished
  task_safe_stopped,  // tick() returned safe_stopped
  ball_caught,
  ball_landed,
  link_collision,
  joint_limit,
  plant_failure,      // CVODE failed; message names it
  trace_error,        // the trace file could not be written; message names it
  invalid_argument,   // bad config / options; message names the field
};

[[nodiscard]] constexpr const char* to_string(RunStatus s) noexcept {
  switch (s) {
    case RunStatus::time_limit: return "time_limit";
    case RunStatus::task_finished: return "task_finished";
    case RunStatus::task_safe_stopped: return "task_safe_stopped";
    case RunStatus::ball_caught: return "ball_caught";
    case RunStatus::ball_landed: return "ball_landed";
    case RunStatus::link_collision: return "link_collision";
    case RunStatus::joint_limit: return "joint_limit";
    case RunStatus::plant_failure: return "plant_failure";
    case RunStatus::trace_error: return "trace_error";
    case RunStatus::invalid_argument: return "invalid_argument";
  }
  return "unknown";
}

struct RunResult {
  RunStatus status = RunStatus::time_limit;
  PlantStatus plant_status = PlantStatus::ok;
  std::string message;              // human-readable reason the run ended
  std::int64_t ticks = 0;           // task ticks executed
  double end_time_s = 0.0;          // simulated time at the end
  std::vector<PlantEvent> events;   // every plant event of the run
  bool caught = false;
  PlantStats stats;
  [[nodiscard]] bool ok() const noexcept {
    return status != RunStatus::plant_failure && status != RunStatus::trace_error &&
           status != RunStatus::invalid_argument;
  }
};

class LockstepRunner {
 public:
  explicit LockstepRunner(const SimConfig& config = {});
  LockstepRunner(const LockstepRunner&) = delete;
  LockstepRunner& operator=(const LockstepRunner&) = delete;

  // The HAL the task is constructed with (stable references for the runner's lifetime).
  [[nodiscard]] retro::hal::Arm& arm() noexcept { return arm_; }
  [[nodiscard]] retro::hal::BallSensor& ball_sensor() noexcept { return camera_; }
  [[nodiscard]] retro::hal::Clock& clock() noexcept { return clock_; }
  [[nodiscard]] SimArm& sim_arm() noexcept { return arm_; }
  [[nodiscard]] SimBallSensor& sim_ball_sensor() noexcept { return camera_; }
  [[nodiscard]] LockstepClock& lockstep_clock() noexcept { return clock_; }
  [[nodiscard]] Plant& plant() noexcept { return plant_; }
  [[nodiscard]] SimRandom& random() noexcept { return rng_; }
  [[nodiscard]] const SimConfig& config() const noexcept { return config_; }

  // New run: time 0, arm at q0 at rest, braked and disabled, actuator torque = g(q0), RNG reseeded
  // (with `seed` if given, else config.seed), sensors cleared, the throw scheduled if given.
  // Returns an empty string or the message of the failure (bad config, non-finite q0, bad throw).
  std::string reset(const JointVector& q0, const std::optional<BallThrow>& ball_throw = std::nullopt,
                    std::optional<std::uint64_t> seed = std::nullopt);

  // Runs the task from the current state until a stop condition (see the top of this file).
  RunResult run(retro::hal::PeriodicTask& task, const RunOptions& options = {});

  // Advance plant, sensors and clock to `t` (>= now) without ticking the task (used by the clock's
  // sleep_until too). Returns ok, or fault on a plant failure.
  retro::hal::Status advance_world_to(retro::hal::Nanoseconds t);

 private:
  SimConfig config_;
  std::string config_error_;
  SimRandom rng_;
  Plant plant_;
  SimArm arm_;
  SimBallSensor camera_;
  LockstepClock clock_;
  bool ready_ = false;
  PlantStatus last_plant_status_ = PlantStatus::ok;
};

// Default start configuration (the Panda "ready" pose), rad.
[[nodiscard]] JointVector panda_ready_pose();

}  // namespace retro::sim
