// Real-time loop and monotonic clock. See realtime_loop.hpp and monotonic_clock.hpp.
#include "retro/hal/linux/realtime_loop.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include "retro/hal/linux/monotonic_clock.hpp"

namespace retro::hal {

Nanoseconds MonotonicClock::now() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<Nanoseconds>(ts.tv_sec) * kNanosecondsPerSecond + ts.tv_nsec;
}

Status MonotonicClock::sleep_until(Nanoseconds deadline) noexcept {
  if (deadline <= now()) return Status::overrun;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline / kNanosecondsPerSecond);
  ts.tv_nsec = static_cast<long>(deadline % kNanosecondsPerSecond);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const int r = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (r == 0) return Status::ok;
    if (r != EINTR) return Status::io_error;
  }
  return Status::io_error;
}

namespace {
void append(char* buf, std::size_t cap, const char* what, int err) noexcept {
  const std::size_t n = std::strlen(buf);
  if (n + 1 >= cap) return;
  std::snprintf(buf + n, cap - n, "%s%s (%s)", n ? "; " : "", what, std::strerror(err));
}
constexpr std::size_t kMaxPrefault = 1024 * 1024;
// Touches `bytes` (<= kMaxPrefault) of stack so that the pages are resident (and locked) before the loop.
__attribute__((noinline)) void prefault(std::size_t bytes) noexcept {
  volatile unsigned char stack[kMaxPrefault];
  (void)stack;
  for (std::size_t i = kMaxPrefault - bytes; i < kMaxPrefault; i += 4096) stack[i] = 0;
  stack[kMaxPrefault - 1] = stack[kMaxPrefault - bytes];
}
}  // namespace

RealtimeSetup setup_realtime(const RealtimeConfig& c) noexcept {
  RealtimeSetup s{};
  if (c.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) s.memory_locked = true;
    else append(s.warning, sizeof s.warning, "mlockall refused: memory may page", errno);
  }
  if (c.prefault_stack_bytes > 0) {
    prefault(c.prefault_stack_bytes < kMaxPrefault ? c.prefault_stack_bytes : kMaxPrefault);
    s.stack_prefaulted = true;
  }
  if (c.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(c.cpu), &set);
    const int r = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (r == 0) s.affinity = true;
    else append(s.warning, sizeof s.warning, "CPU affinity refused", r);
  }
  if (c.priority > 0) {
    sched_param p{};
    p.sched_priority = c.priority;
    const int r = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    if (r == 0) s.fifo = true;
    else append(s.warning, sizeof s.warning, "SCHED_FIFO refused (needs CAP_SYS_NICE or rtprio limit): running SCHED_OTHER", r);
  }
  if (s.warning[0] != '\0') std::fprintf(stderr, "retro realtime: warning: %s\n", s.warning);
  return s;
}

void LoopStats::record(Nanoseconds latency, Nanoseconds tick_duration) noexcept {
  if (ticks == 0 || latency < latency_min) latency_min = latency;
  if (ticks == 0 || latency > latency_max) latency_max = latency;
  ++ticks;
  latency_sum += static_cast<double>(latency);
  if (tick_duration > tick_max) tick_max = tick_duration;
  const Nanoseconds us = latency < 0 ? 0 : latency / 1000;
  if (us < static_cast<Nanoseconds>(kBins)) ++histogram[static_cast<std::size_t>(us)];
  else ++overflow;
}

Nanoseconds LoopStats::latency_percentile(double fraction) const noexcept {
  if (ticks == 0) return 0;
  const double want = fraction * static_cast<double>(ticks);
  double seen = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    seen += histogram[i];
    if (seen >= want) return static_cast<Nanoseconds>(i + 1) * 1000;
  }
  return static_cast<Nanoseconds>(kBins) * 1000;
}

LoopExit RealtimeLoop::run(PeriodicTask& task, Clock& clock, Nanoseconds start) noexcept {
  stats_ = LoopStats{};
  const Nanoseconds period = config_.period > 0 ? config_.period : 1'000'000;
  Nanoseconds deadline = start != 0 ? start : clock.now() + period;
  int consecutive = 0;
  for (;;) {
    if (config_.stop != nullptr && config_.stop->load(std::memory_order_relaxed)) return LoopExit::stopped;
    if (config_.max_ticks != 0 && stats_.ticks >= config_.max_ticks) return LoopExit::max_ticks;
    const Status s = clock.sleep_until(deadline);
    if (s == Status::io_error) {
      task.on_abort();
      return LoopExit::clock_error;
    }
    const Nanoseconds woke = clock.now();
    const TickOutcome outcome = task.tick(deadline);
    const Nanoseconds done = clock.now();
    stats_.record(woke - deadline, done - woke);
    if (outcome == TickOutcome::finished) return LoopExit::finished;
    if (outcome == TickOutcome::safe_stopped) return LoopExit::safe_stopped;
    Nanoseconds next = deadline + period;
    if (done > next) {  // overrun: this tick ran into the next period
      ++stats_.overruns;
      ++consecutive;
      if (config_.policy == OverrunPolicy::safe_stop || consecutive > config_.max_consecutive_overruns) {
        task.on_abort();
        return LoopExit::overrun_stop;
      }
      if (config_.policy == OverrunPolicy::skip) {
        const Nanoseconds missed = (done - next) / period + 1;
        stats_.skipped_periods += static_cast<std::uint64_t>(missed);
        next += missed * period;
      } else {  // hold: re-anchor at the late wake-up
        next = done + period;
      }
    } else {
      consecutive = 0;
    }
    deadline = next;
  }
}

}  // namespace retro::hal
