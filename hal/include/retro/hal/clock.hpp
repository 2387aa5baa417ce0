#pragma once
// The clock contract. Time is a signed 64-bit count of nanoseconds on a monotonic clock whose epoch
// is backend-defined (boot for CLOCK_MONOTONIC, the start of the run for the lockstep simulator).
// The controller only ever sees this clock, so the same code runs in real time and in lockstep.
#include <cstdint>

#include "retro/hal/status.hpp"

namespace retro::hal {

using Nanoseconds = std::int64_t;

inline constexpr Nanoseconds kNanosecondsPerSecond = 1'000'000'000;

[[nodiscard]] constexpr double to_seconds(Nanoseconds t) noexcept {
  return static_cast<double>(t) * 1e-9;
}
[[nodiscard]] constexpr Nanoseconds from_seconds(double s) noexcept {
  return static_cast<Nanoseconds>(s * 1e9 + (s >= 0 ? 0.5 : -0.5));
}

class Clock {
 public:
  virtual ~Clock() = default;
  // Current monotonic time. Never fails; never goes backwards.
  [[nodiscard]] virtual Nanoseconds now() noexcept = 0;
  // Block until `deadline` (absolute). Returns ok on wake-up at or after the deadline,
  // overrun if the deadline had already passed on entry (no sleep happens), io_error if the OS call
  // failed. A lockstep clock returns ok immediately after advancing simulated time to the deadline.
  virtual Status sleep_until(Nanoseconds deadline) noexcept = 0;
};

}  // namespace retro::hal
