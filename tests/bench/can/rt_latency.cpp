// Wake-up latency and overruns of the real-time loop (reported, never asserted).
//   rt_latency [seconds=60] [period_us=1000] [priority=80] [cpu=-1]
// Prints one JSON line with the figures; docs/hal.md quotes its output.
#include <cstdio>
#include <cstdlib>

#include "retro/hal/linux/monotonic_clock.hpp"
#include "retro/hal/linux/realtime_loop.hpp"

namespace {
class Idle final : public retro::hal::PeriodicTask {
 public:
  retro::hal::TickOutcome tick(retro::hal::Nanoseconds) noexcept override { return retro::hal::TickOutcome::running; }
  void on_abort() noexcept override {}
};
}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 60.0;
  const long period_us = argc > 2 ? std::atol(argv[2]) : 1000;
  retro::hal::RealtimeConfig c{};
  c.period = period_us * 1000;
  c.priority = argc > 3 ? std::atoi(argv[3]) : 80;
  c.cpu = argc > 4 ? std::atoi(argv[4]) : -1;
  c.max_ticks = static_cast<std::uint64_t>(seconds * 1e6 / static_cast<double>(period_us));
  c.max_consecutive_overruns = 1 << 30;
  const retro::hal::RealtimeSetup s = retro::hal::setup_realtime(c);
  retro::hal::MonotonicClock clock;
  Idle task;
  retro::hal::RealtimeLoop loop(c);
  const auto exit = loop.run(task, clock);
  const auto& st = loop.stats();
  std::printf(
      "{\"seconds\": %.1f, \"period_us\": %ld, \"fifo\": %s, \"mlock\": %s, \"ticks\": %llu, \"overruns\": %llu, "
      "\"skipped\": %llu, \"latency_us\": {\"min\": %.1f, \"mean\": %.1f, \"p99\": %.1f, \"p999\": %.1f, \"max\": %.1f}, "
      "\"exit\": \"%s\"}\n",
      seconds, period_us, s.fifo ? "true" : "false", s.memory_locked ? "true" : "false",
      static_cast<unsigned long long>(st.ticks), static_cast<unsigned long long>(st.overruns),
      static_cast<unsigned long long>(st.skipped_periods), st.latency_min / 1e3, st.latency_mean() / 1e3,
      st.latency_percentile(0.99) / 1e3, st.latency_percentile(0.999) / 1e3, st.latency_max / 1e3,
      retro::hal::to_string(exit));
  return 0;
}
