#pragma once
// ControllerTask: the glue between a catching controller (retro::control::CatchingController) and the
// HAL. A retro::hal::PeriodicTask: every tick it reads hal::Arm and hal::BallSensor, turns them into the
// controller's TickInput, runs the controller and writes its command. The same task runs under the
// real-time loop and under the lockstep simulator.
//
// Power: the first tick requests enable(mode) (position or torque, from the controller's settings); no
// command is written until the arm reports `enabled` (at most enable_timeout_ticks ticks, then the task
// safe-stops). A controller fault or a failed write requests quick_stop() and ends with safe_stopped.
// An arm that faults, or leaves `enabled` after it was enabled, is handed to the controller as
// arm_fault (so its safe stop and event log carry the reason), then quick-stopped: safe_stopped.
// Per-tick timing of the controller call (the compute time) is measured with the optional `now_ns`
// function pointer (host: CLOCK_MONOTONIC; none on targets without a cheap clock).
//
// Real-time: no allocation, no exceptions; the observation buffer is a fixed array.
#include <cstddef>
#include <cstdint>

#include "retro/control/controller_types.hpp"
#include "retro/hal/arm.hpp"
#include "retro/hal/ball_sensor.hpp"
#include "retro/hal/clock.hpp"
#include "retro/hal/periodic_task.hpp"

namespace retro::hal {

template <typename Controller>
class ControllerTask final : public PeriodicTask {
 public:
  using S = typename Controller::S;
  using NowFn = std::int64_t (*)() noexcept;

  ControllerTask(Controller& controller, Arm& arm, BallSensor& sensor, Clock& clock, NowFn now_ns = nullptr) noexcept
      : controller_(controller), arm_(arm), sensor_(sensor), clock_(clock), now_ns_(now_ns) {}

  int enable_timeout_ticks = 500;

  TickOutcome tick(Nanoseconds now) noexcept override {
    ++ticks_;
    const bool torque = controller_.settings().command_interface == control::CommandInterface::torque;
    const ControlMode mode = torque ? ControlMode::torque : ControlMode::position;
    if (!enable_requested_) {
      arm_.enable(mode);
      enable_requested_ = true;
    }
    JointState js;
    const Status rs = arm_.read(js);
    // Observations (drained every tick, even while enabling, so that no stale frame piles up)
    control::TickInput<S> in;
    in.now_s = static_cast<S>(to_seconds(now));
    std::size_t count = 0;
    const Status bs = sensor_.read(obs_, kBuffer, count);
    in.ball_sensor_error = bs == Status::io_error;
    int n = 0;
    const std::size_t max_obs = static_cast<std::size_t>(control::kMaxObservationsPerTick);
    const std::size_t first = count > max_obs ? count - max_obs : 0;  // keep the newest frames
    for (std::size_t j = first; j < count && j < kBuffer; ++j) {
      auto& o = in.observations[n++];
      o.t_s = static_cast<S>(to_seconds(obs_[j].stamp));
      o.position_m = obs_[j].position_m.template cast<S>();
      o.valid = obs_[j].valid;
    }
    in.observation_count = n;

    const ArmState as = arm_.state();
    if (as != ArmState::enabled) {
      if (as == ArmState::fault || ticks_ > enable_timeout_ticks || was_enabled_) {
        // The controller sees the fault too, so that its safe stop and its event log name it.
        in.q = js.q.template cast<S>();
        in.qd = js.qd.template cast<S>();
        in.joint_stamp_s = static_cast<S>(to_seconds(js.stamp));
        in.joint_ok = false;
        in.arm_fault = true;
        controller_.tick(in, out_);
        arm_.quick_stop();
        last_outcome_ = TickOutcome::safe_stopped;
        return last_outcome_;
      }
      return TickOutcome::running;  // still enabling
    }
    was_enabled_ = true;
    in.q = js.q.template cast<S>();
    in.qd = js.qd.template cast<S>();
    in.joint_stamp_s = static_cast<S>(to_seconds(js.stamp));
    in.tau = js.tau.template cast<S>();
    in.tau_valid = arm_.info().measures_torque;
    in.joint_ok = rs == Status::ok;
    in.arm_fault = rs == Status::fault;
    for (int i = 0; i < kArmJoints; ++i)
      if ((js.flags[static_cast<std::size_t>(i)] & joint_flag::fault) != 0) in.arm_fault = true;

    const std::int64_t t_begin = now_ns_ != nullptr ? now_ns_() : 0;
    controller_.tick(in, out_);
    last_compute_ns_ = now_ns_ != nullptr ? now_ns_() - t_begin : 0;

    if (out_.request_quick_stop) {
      arm_.quick_stop();
      last_outcome_ = TickOutcome::safe_stopped;
      return last_outcome_;
    }
    ArmCommand cmd;
    cmd.mode = mode;
    cmd.value = out_.value.template cast<double>();
    cmd.stamp = now;
    if (arm_.write(cmd) != Status::ok) {
      arm_.quick_stop();
      last_outcome_ = TickOutcome::safe_stopped;
      return last_outcome_;
    }
    last_outcome_ = out_.finished ? TickOutcome::finished : TickOutcome::running;
    return last_outcome_;
  }

  void on_abort() noexcept override { arm_.quick_stop(); }

  [[nodiscard]] const control::TickOutput<S>& last_output() const noexcept { return out_; }
  [[nodiscard]] std::int64_t last_compute_ns() const noexcept { return last_compute_ns_; }
  [[nodiscard]] std::int64_t ticks() const noexcept { return ticks_; }
  [[nodiscard]] Clock& clock() noexcept { return clock_; }

 private:
  static constexpr std::size_t kBuffer = 16;
  Controller& controller_;
  Arm& arm_;
  BallSensor& sensor_;
  Clock& clock_;
  NowFn now_ns_ = nullptr;
  BallObservation obs_[kBuffer]{};
  control::TickOutput<S> out_{};
  std::int64_t last_compute_ns_ = 0;
  std::int64_t ticks_ = 0;
  bool enable_requested_ = false;
  bool was_enabled_ = false;  // leaving `enabled` later (fault, someone else's quick stop) is a fault
  TickOutcome last_outcome_ = TickOutcome::running;
};

}  // namespace retro::hal
