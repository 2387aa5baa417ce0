#pragma once
// The real-time periodic executor: calls PeriodicTask::tick() on absolute deadlines.
//
// setup_realtime() (once, before the loop) asks for SCHED_FIFO at `priority` and pins the thread to
// `cpu`, locks memory (mlockall(MCL_CURRENT | MCL_FUTURE)) and prefaults `prefault_stack_bytes` of
// stack. Each request that the system refuses (no CAP_SYS_NICE, RLIMIT_MEMLOCK, no such CPU) becomes
// a warning in RealtimeSetup, printed once to stderr; it is not a failure.
//
// run() sleeps with Clock::sleep_until to each deadline (MonotonicClock: clock_nanosleep absolute),
// records the wake-up latency (wake-up minus deadline) and the tick duration, and applies the overrun
// policy when a tick ends after the next deadline:
//   skip      drop the missed deadlines and continue on the original grid (skipped periods counted)
//   hold      keep every tick: re-anchor the grid at the late wake-up (the schedule shifts)
//   safe_stop call task.on_abort() and return
// More than max_consecutive_overruns in a row always ends in safe_stop. Statistics are fixed-size
// (a 1 us histogram up to 2 ms plus overflow), so the loop never allocates.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "retro/hal/clock.hpp"
#include "retro/hal/periodic_task.hpp"

namespace retro::hal {

enum class OverrunPolicy : std::uint8_t { skip = 0, hold, safe_stop };
[[nodiscard]] constexpr const char* to_string(OverrunPolicy p) noexcept {
  switch (p) {
    case OverrunPolicy::skip: return "skip";
    case OverrunPolicy::hold: return "hold";
    case OverrunPolicy::safe_stop: return "safe_stop";
  }
  return "unknown";
}

struct RealtimeConfig {
  Nanoseconds period = 1'000'000;
  int priority = 80;        // SCHED_FIFO priority 1..99; 0: leave the scheduler alone
  int cpu = -1;             // pin to this CPU; -1: no affinity
  bool lock_memory = true;  // mlockall
  std::size_t prefault_stack_bytes = 256 * 1024;
  OverrunPolicy policy = OverrunPolicy::skip;
  int max_consecutive_overruns = 10;
  std::uint64_t max_ticks = 0;   // 0: until the task finishes or stop is set
  const std::atomic<bool>* stop = nullptr;  // set from another thread or a signal handler to stop
};

struct RealtimeSetup {
  bool fifo = false, affinity = false, memory_locked = false, stack_prefaulted = false;
  char warning[512] = {};  // empty when everything was granted
};
// Applies the process/thread settings of `config` to the calling thread. Never fails.
RealtimeSetup setup_realtime(const RealtimeConfig& config) noexcept;

enum class LoopExit : std::uint8_t { finished = 0, safe_stopped, stopped, overrun_stop, max_ticks, clock_error };
[[nodiscard]] constexpr const char* to_string(LoopExit e) noexcept {
  switch (e) {
    case LoopExit::finished: return "finished";
    case LoopExit::safe_stopped: return "safe_stopped";
    case LoopExit::stopped: return "stopped";
    case LoopExit::overrun_stop: return "overrun_stop";
    case LoopExit::max_ticks: return "max_ticks";
    case LoopExit::clock_error: return "clock_error";
  }
  return "unknown";
}

struct LoopStats {
  static constexpr std::size_t kBins = 2000;  // 1 us bins, [0, 2 ms); larger values in overflow
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;         // ticks that ended after the next deadline
  std::uint64_t skipped_periods = 0;  // deadlines dropped by the skip policy
  Nanoseconds latency_min = 0, latency_max = 0;
  double latency_sum = 0.0;           // ns, for the mean
  Nanoseconds tick_max = 0;           // longest tick() duration, ns
  std::array<std::uint32_t, kBins> histogram{};
  std::uint64_t overflow = 0;
  void record(Nanoseconds latency, Nanoseconds tick_duration) noexcept;
  [[nodiscard]] double latency_mean() const noexcept { return ticks ? latency_sum / static_cast<double>(ticks) : 0.0; }
  // Latency (ns, bin upper edge) below which `fraction` of the ticks woke; kBins us when in overflow.
  [[nodiscard]] Nanoseconds latency_percentile(double fraction) const noexcept;
};

class RealtimeLoop {
 public:
  explicit RealtimeLoop(const RealtimeConfig& config) noexcept : config_(config) {}
  // Runs `task` on `clock` from `start` (the first deadline; 0: one period from now).
  LoopExit run(PeriodicTask& task, Clock& clock, Nanoseconds start = 0) noexcept;
  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }

 private:
  RealtimeConfig config_;
  LoopStats stats_{};
};

}  // namespace retro::hal
