#pragma once
// Fault injection behind the HAL contracts: decorators that sit between a task and any hal::Arm,
// hal::BallSensor or hal::PeriodicTask and corrupt what passes through during scheduled windows
// (in the spirit of ArduPilot SITL's failure parameters). They wrap the simulated HAL of the lockstep
// runner in the fault campaign (tests/sim/test_fault_injection.cpp, docs/faults.md), and because they
// only see the contracts they wrap a real backend just as well, e.g. for a bench test on the drives.
//
// Each injector holds one FaultWindow (what, from when, for how long, which joint, how much) and counts
// how often it corrupted a call (`injections()`), so a test can check the fault actually happened.
// Faults on the CAN bus itself (EMCY, heartbeat loss, bus-off, missed SYNC, wrong lengths, floods) are
// injected on the bus and tested in tests/can; they are not repeated here.
//
// Failure modes: none of these calls fails on its own; each returns what the wrapped object returned
// unless the fault replaces it (documented per FaultKind).
#include <cstddef>
#include <cstdint>

#include "retro/hal/arm.hpp"
#include "retro/hal/ball_sensor.hpp"
#include "retro/hal/periodic_task.hpp"
#include "retro/sim/plant.hpp"

namespace retro::sim {

enum class FaultKind : std::uint8_t {
  none = 0,
  // hal::Arm::read()
  joint_nan,        // q[joint] = NaN in the returned state
  joint_inf,        // qd[joint] = +inf
  joint_frozen,     // the state (values and stamp) of the window's first read is returned again and again
  encoder_jump,     // q[joint] += magnitude rad from the window start on (stays: a re-homing encoder)
  drive_fault,      // read() returns fault with joint_flag::fault on `joint`; state() reports fault
  // hal::Arm::write() (judged on the command's stamp)
  drive_stuck,      // the drive of `joint` stops following: it keeps the last value written before the window
  drive_lag,        // the drive of `joint` follows through a first-order lag of `magnitude` s
  drive_offset,     // the drive of `joint` adds `magnitude` to its command (N m in torque mode, rad in
                    // position mode): a runaway or biased drive
  // hal::BallSensor::read()
  camera_dropout,   // observations are swallowed: no_data
  ball_nan,         // every observation's position becomes NaN (still marked valid)
  camera_frozen,    // the window's first observation is delivered again every call (old stamp)
  // hal::PeriodicTask::tick()
  deadline_overrun, // the wrapped task is not ticked: the arm holds its last command (the real-time
                    // loop's `skip` overrun policy, seen from the plant)
  // the plant itself (PlantDisturbance), from the window's start to its end
  link_force,       // the force `force_n` (N, base frame) on the origin of frame `joint` (1..7 links,
                    // 8 hand, 9 TCP): someone or something pushing the arm
  payload,          // the TCP payload becomes `magnitude` kg (the controller's model keeps 0.1 kg)
};

[[nodiscard]] const char* to_string(FaultKind k) noexcept;

struct FaultWindow {
  FaultKind kind = FaultKind::none;
  retro::hal::Nanoseconds start = 0;     // first affected time (HAL clock, the call's sample/tick time)
  retro::hal::Nanoseconds duration = 0;  // length; <= 0 means until the end of the run
  int joint = 0;                         // 0..6 for the joint faults
  double magnitude = 0.0;                // encoder_jump: rad; drive_lag: s; drive_offset: N m or rad; payload: kg
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();  // link_force: N, base frame
  [[nodiscard]] bool active(retro::hal::Nanoseconds t) const noexcept {
    return kind != FaultKind::none && t >= start && (duration <= 0 || t < start + duration);
  }
};

// hal::Arm with joint-sensor and drive faults. The window is judged on the returned sample's stamp.
class FaultyArm final : public retro::hal::Arm {
 public:
  FaultyArm(retro::hal::Arm& inner, const FaultWindow& window) noexcept : inner_(inner), window_(window) {}
  [[nodiscard]] retro::hal::ArmInfo info() const noexcept override { return inner_.info(); }
  retro::hal::Status read(retro::hal::JointState& out) noexcept override;
  retro::hal::Status write(const retro::hal::ArmCommand& command) noexcept override;
  retro::hal::Status enable(retro::hal::ControlMode mode) noexcept override { return inner_.enable(mode); }
  // disable() is the fault reset: it clears a latched drive_fault (a window still open faults again).
  retro::hal::Status disable() noexcept override {
    drive_faulted_ = false;
    return inner_.disable();
  }
  retro::hal::Status quick_stop() noexcept override {
    ++quick_stops_;
    return inner_.quick_stop();
  }
  [[nodiscard]] retro::hal::ArmState state() const noexcept override;
  [[nodiscard]] std::uint64_t injections() const noexcept { return injections_; }
  [[nodiscard]] std::uint64_t quick_stops() const noexcept { return quick_stops_; }

 private:
  retro::hal::Arm& inner_;
  FaultWindow window_;
  retro::hal::JointState frozen_{};
  bool have_frozen_ = false;
  bool drive_faulted_ = false;  // latched: a drive fault stays until disable() in real drives too
  double last_value_ = 0.0;     // the joint's last command (drive_stuck, drive_lag)
  retro::hal::Nanoseconds last_stamp_ = 0;
  bool have_last_ = false;
  bool stuck_ = false;
  std::uint64_t injections_ = 0;
  std::uint64_t quick_stops_ = 0;
};

// hal::BallSensor with camera faults. The window is judged on each observation's exposure stamp
// (camera_dropout also on the reader's clock, so that a dropout swallows frames whatever their stamp).
class FaultyBallSensor final : public retro::hal::BallSensor {
 public:
  FaultyBallSensor(retro::hal::BallSensor& inner, retro::hal::Clock& clock, const FaultWindow& window) noexcept
      : inner_(inner), clock_(clock), window_(window) {}
  retro::hal::Status read(retro::hal::BallObservation* out, std::size_t capacity, std::size_t& count) noexcept override;
  [[nodiscard]] std::uint64_t dropped() const noexcept override { return inner_.dropped() + swallowed_; }
  [[nodiscard]] std::uint64_t injections() const noexcept { return injections_; }

 private:
  retro::hal::BallSensor& inner_;
  retro::hal::Clock& clock_;
  FaultWindow window_;
  retro::hal::BallObservation frozen_{};
  bool have_frozen_ = false;
  std::uint64_t swallowed_ = 0;
  std::uint64_t injections_ = 0;
};

// hal::PeriodicTask that applies a link_force or payload window to the plant before each tick of the
// wrapped task (the plant then integrates the disturbance until the next tick). Failure: a plant call
// that refuses the value leaves the plant undisturbed (injections() stays 0).
class PlantDisturbance final : public retro::hal::PeriodicTask {
 public:
  PlantDisturbance(retro::hal::PeriodicTask& inner, Plant& plant, const FaultWindow& window) noexcept
      : inner_(inner), plant_(plant), window_(window) {}
  retro::hal::TickOutcome tick(retro::hal::Nanoseconds now) noexcept override;
  void on_abort() noexcept override { inner_.on_abort(); }
  [[nodiscard]] std::uint64_t injections() const noexcept { return injections_; }

 private:
  retro::hal::PeriodicTask& inner_;
  Plant& plant_;
  FaultWindow window_;
  bool applied_ = false;
  std::uint64_t injections_ = 0;
};

// hal::PeriodicTask that skips the wrapped task's ticks inside a deadline_overrun window.
class OverrunTask final : public retro::hal::PeriodicTask {
 public:
  OverrunTask(retro::hal::PeriodicTask& inner, const FaultWindow& window) noexcept : inner_(inner), window_(window) {}
  retro::hal::TickOutcome tick(retro::hal::Nanoseconds now) noexcept override;
  void on_abort() noexcept override { inner_.on_abort(); }
  [[nodiscard]] std::uint64_t injections() const noexcept { return injections_; }

 private:
  retro::hal::PeriodicTask& inner_;
  FaultWindow window_;
  std::uint64_t injections_ = 0;
};

}  // namespace retro::sim
