#pragma once
// The HAL clock on CLOCK_MONOTONIC: now() with clock_gettime, sleep_until() with
// clock_nanosleep(TIMER_ABSTIME) (absolute deadlines, so wake-ups do not drift), retried on EINTR.
#include "retro/hal/clock.hpp"

namespace retro::hal {

class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] Nanoseconds now() noexcept override;
  // ok after sleeping to the deadline; overrun (no sleep) when it had passed; io_error if the call failed.
  Status sleep_until(Nanoseconds deadline) noexcept override;
};

}  // namespace retro::hal
