#pragma once
// The control tick, as both executors see it: the real-time loop (hal/realtime_loop) calls it on
// absolute deadlines; the lockstep simulator calls it between plant steps. The task itself talks to
// the world only through the Arm, BallSensor and Clock contracts it was constructed with.
#include <cstdint>

#include "retro/hal/clock.hpp"

namespace retro::hal {

enum class TickOutcome : std::uint8_t {
  running = 0,   // keep calling
  finished,      // the task is done (e.g. the catch ended); the executor stops cleanly
  safe_stopped,  // the task put the arm in its safe state; the executor stops
};

class PeriodicTask {
 public:
  virtual ~PeriodicTask() = default;
  // One control period. `now` is the tick's nominal deadline on the executor's clock.
  // Must not block, allocate or make system calls other than through the HAL contracts.
  virtual TickOutcome tick(Nanoseconds now) noexcept = 0;
  // Called by the executor when it must stop the task early (overrun policy, signal, fault).
  virtual void on_abort() noexcept = 0;
};

}  // namespace retro::hal
