#pragma once
// The simulated clock (retro::hal::Clock). Time only moves when the lockstep runner (or a task calling
// sleep_until) advances it; the epoch is the start of the run (t = 0).
#include <functional>

#include "retro/hal/clock.hpp"

namespace retro::sim {

class LockstepClock final : public retro::hal::Clock {
 public:
  // Called by sleep_until(deadline) to advance the world (plant, sensors) to `deadline`; it must set the
  // clock itself (set_time). Without an advancer sleep_until just moves the clock.
  using Advancer = std::function<retro::hal::Status(retro::hal::Nanoseconds deadline)>;

  explicit LockstepClock(retro::hal::Nanoseconds start = 0) noexcept : now_(start) {}
  [[nodiscard]] retro::hal::Nanoseconds now() noexcept override { return now_; }
  // overrun if deadline < now (nothing happens); otherwise advances to deadline and returns ok (or the
  // advancer's failure status).
  retro::hal::Status sleep_until(retro::hal::Nanoseconds deadline) noexcept override;

  // Runner side. set_time refuses to go backwards (returns false and keeps the time).
  bool set_time(retro::hal::Nanoseconds t) noexcept;
  void reset(retro::hal::Nanoseconds t = 0) noexcept { now_ = t; }
  void set_advancer(Advancer advancer) { advancer_ = std::move(advancer); }

 private:
  retro::hal::Nanoseconds now_;
  Advancer advancer_;
};

}  // namespace retro::sim
