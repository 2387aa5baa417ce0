// `retro timing`: worst-case timing of the control tick.
//
//   retro timing --throws 400 --seed 1                 # worst-case inputs, per-state table + log histogram
//   retro timing --inputs nominal --method retro       # the plant's throw distribution, one method
//   retro timing --throws 20 --json                    # one JSON document (tests read it)
//   retro timing --csv out/ticks.csv                   # every controller tick: throw, state, ns, flags
//   retro timing --rt --rt-seconds 60                  # periodic real-time thread, cyclictest-style report
//   retro timing --check-equivalence --throws 3        # the rig reproduces run_catch tick by tick
//   valgrind --tool=callgrind --collect-atstart=no retro timing --probe   # instruction counts per tick
//
// The controller's tick() is timed by ControllerTask with the steady clock (outside the firmware); the
// plant (CVODE) runs between ticks and is not part of the figure. Nothing here is asserted: timing is
// reported (docs/verification.md).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "retro/hal/linux/monotonic_clock.hpp"
#include "retro/hal/linux/realtime_loop.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/atomic_file.hpp"
#include "retro_tools/command.hpp"
#include "retro_tools/progress.hpp"
#include "retro_tools/timing_harness.hpp"

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define RETRO_HAVE_CALLGRIND 1
#endif
#endif
#ifndef RETRO_HAVE_CALLGRIND
#define RETRO_HAVE_CALLGRIND 0
#define CALLGRIND_TOGGLE_COLLECT
#define CALLGRIND_DUMP_STATS_AT(s) ((void)(s))
#endif

namespace {

using retro::control::ControllerState;
using retro::tools::LogHistogram;
using retro::tools::StateTiming;
using retro::tools::TimingRig;
using retro::tools::TimingThrow;
using retro::tools::TimingTick;
namespace flag = retro::tools::timing_flag;

constexpr int kStates = retro::tools::kTimingStates;

const char* state_name(int s) { return retro::control::to_string(static_cast<ControllerState>(s)); }

double wall_s(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct ThrowRecord {
  std::string profile, method, status, end_state;
  std::uint64_t steps = 0, controller_ticks = 0;
};

struct Coverage {
  std::uint64_t limit = 0, escalation = 0, adjustment = 0, replan = 0, kl = 0, non_finite = 0, begun = 0;
  std::uint64_t max_obs_ticks = 0;  // ticks with kMaxObservationsPerTick frames
  int max_obs = 0;
  void add(const TimingTick& t) {
    if (t.flags & flag::limit) ++limit;
    if (t.flags & flag::escalation) ++escalation;
    if (t.flags & flag::adjustment) ++adjustment;
    if (t.flags & flag::replan) ++replan;
    if (t.flags & flag::kl_trigger) ++kl;
    if (t.flags & flag::non_finite) ++non_finite;
    if (t.flags & flag::solve_begun) ++begun;
    if (t.observations >= retro::control::kMaxObservationsPerTick) ++max_obs_ticks;
    max_obs = std::max<int>(max_obs, t.observations);
  }
};

struct Report {
  std::array<StateTiming, kStates> per_state{};
  StateTiming all{};
  std::array<StateTiming, kStates> per_state_cpu{};  // thread CPU time of the same ticks
  StateTiming all_cpu{};
  std::array<LogHistogram, kStates> hist{};
  LogHistogram hist_all{};
  Coverage coverage{};
};

Report analyse(const std::vector<TimingTick>& ticks) {
  Report r;
  std::array<std::vector<TimingTick>, kStates> by_state;
  for (const auto& t : ticks) {
    const int s = t.state < kStates ? t.state : kStates - 1;
    by_state[static_cast<std::size_t>(s)].push_back(t);
    r.hist[static_cast<std::size_t>(s)].add(t.ns);
    r.hist_all.add(t.ns);
    r.coverage.add(t);
  }
  for (std::size_t s = 0; s < static_cast<std::size_t>(kStates); ++s) {
    r.per_state[s] = retro::tools::state_timing(by_state[s]);
    r.per_state_cpu[s] = retro::tools::state_timing(by_state[s], true);
  }
  std::vector<TimingTick> all = ticks;
  r.all = retro::tools::state_timing(all);
  r.all_cpu = retro::tools::state_timing(all, true);
  return r;
}

std::string us(std::int64_t ns) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", static_cast<double>(ns) * 1e-3);
  return b;
}

std::string bin_label(int b) {
  auto fmt = [](std::int64_t ns) {
    char buf[32];
    if (ns >= 1'000'000'000) std::snprintf(buf, sizeof buf, "%llds", static_cast<long long>(ns / 1'000'000'000));
    else if (ns >= 1'000'000) std::snprintf(buf, sizeof buf, "%lldms", static_cast<long long>(ns / 1'000'000));
    else std::snprintf(buf, sizeof buf, "%lldus", static_cast<long long>(ns / 1000));
    return std::string(buf);
  };
  if (b == 0) return "[0, 1us)";
  if (b == LogHistogram::kBins - 1) return "[" + fmt(LogHistogram::lower_ns(b)) + ", inf)";
  return "[" + fmt(LogHistogram::lower_ns(b)) + ", " + fmt(LogHistogram::lower_ns(b + 1)) + ")";
}

void print_table(const std::array<StateTiming, kStates>& per_state, const StateTiming& all) {
  std::printf("%-11s %9s %9s %9s %9s %9s %9s  %s\n", "state", "count", "median_us", "p99_us", "p99.9_us", "max_us",
              "mean_us", "max at (throw, tick)");
  auto row = [](const char* name, const StateTiming& s) {
    if (s.count == 0) {
      std::printf("%-11s %9llu %9s %9s %9s %9s %9s\n", name, 0ULL, "-", "-", "-", "-", "-");
      return;
    }
    std::printf("%-11s %9llu %9s %9s %9s %9s %9.1f  (%u, %u)\n", name, static_cast<unsigned long long>(s.count),
                us(s.median).c_str(), us(s.p99).c_str(), us(s.p999).c_str(), us(s.max).c_str(), s.mean * 1e-3,
                s.max_throw, s.max_tick);
  };
  for (int s = 0; s < kStates; ++s) row(state_name(s), per_state[static_cast<std::size_t>(s)]);
  row("all", all);
}

void print_tables(const Report& r) {
  std::printf("controller tick, steady clock (wall time, includes any preemption of the thread):\n");
  print_table(r.per_state, r.all);
  std::printf("\nthe same ticks in thread CPU time (CLOCK_THREAD_CPUTIME_ID: without the time the thread was not "
              "running):\n");
  print_table(r.per_state_cpu, r.all_cpu);
}

void print_histogram(const Report& r) {
  std::printf("\ncontroller tick time, log-scale bins (ticks per bin and state; '#' = log10 of the all-state count)\n");
  std::printf("%-16s", "bin");
  for (int s = 0; s < kStates; ++s)
    if (r.per_state[static_cast<std::size_t>(s)].count) std::printf(" %10s", state_name(s));
  std::printf(" %10s\n", "all");
  int lo = LogHistogram::kBins, hi = -1;
  for (int b = 0; b < LogHistogram::kBins; ++b)
    if (r.hist_all.count[static_cast<std::size_t>(b)]) {
      lo = std::min(lo, b);
      hi = std::max(hi, b);
    }
  for (int b = lo; b <= hi; ++b) {
    std::printf("%-16s", bin_label(b).c_str());
    for (int s = 0; s < kStates; ++s)
      if (r.per_state[static_cast<std::size_t>(s)].count)
        std::printf(" %10llu", static_cast<unsigned long long>(r.hist[static_cast<std::size_t>(s)].count[static_cast<std::size_t>(b)]));
    const auto n = r.hist_all.count[static_cast<std::size_t>(b)];
    std::printf(" %10llu ", static_cast<unsigned long long>(n));
    const int bars = n > 0 ? 1 + static_cast<int>(std::log10(static_cast<double>(n))) : 0;
    for (int i = 0; i < bars; ++i) std::putchar('#');
    std::putchar('\n');
  }
}

void print_coverage(const Coverage& c, const std::vector<ThrowRecord>& throws) {
  std::printf("\nworst-case coverage: %llu ticks clamped by a command limit, %llu with a regularisation escalation, "
              "%llu adjustments, %llu re-plan swaps, %llu KL triggers, %llu solves begun, %llu ticks with %d camera "
              "frames (max %d), %llu non-finite commands\n",
              static_cast<unsigned long long>(c.limit), static_cast<unsigned long long>(c.escalation),
              static_cast<unsigned long long>(c.adjustment), static_cast<unsigned long long>(c.replan),
              static_cast<unsigned long long>(c.kl), static_cast<unsigned long long>(c.begun),
              static_cast<unsigned long long>(c.max_obs_ticks), retro::control::kMaxObservationsPerTick, c.max_obs,
              static_cast<unsigned long long>(c.non_finite));
  std::map<std::string, int> ends;
  for (const auto& t : throws) ++ends[t.status];
  std::printf("throws ended:");
  for (const auto& [k, v] : ends) std::printf(" %s %d", k.c_str(), v);
  std::printf("\n");
}

nlohmann::json stats_json(const StateTiming& s) {
  return {{"count", s.count},   {"min_ns", s.min},   {"median_ns", s.median}, {"p99_ns", s.p99},
          {"p999_ns", s.p999},  {"max_ns", s.max},   {"mean_ns", s.mean},     {"max_throw", s.max_throw},
          {"max_tick", s.max_tick}};
}

nlohmann::json report_json(const Report& r) {
  nlohmann::json j;
  nlohmann::json states = nlohmann::json::object();
  nlohmann::json hist = nlohmann::json::object();
  std::vector<std::int64_t> edges;
  for (int b = 0; b < LogHistogram::kBins; ++b) edges.push_back(LogHistogram::lower_ns(b));
  hist["lower_ns"] = edges;
  nlohmann::json states_cpu = nlohmann::json::object();
  for (int s = 0; s < kStates; ++s) {
    states_cpu[state_name(s)] = stats_json(r.per_state_cpu[static_cast<std::size_t>(s)]);
    states[state_name(s)] = stats_json(r.per_state[static_cast<std::size_t>(s)]);
    hist[state_name(s)] = r.hist[static_cast<std::size_t>(s)].count;
  }
  hist["all"] = r.hist_all.count;
  j["states"] = states;
  j["all"] = stats_json(r.all);
  j["states_cpu"] = states_cpu;
  j["all_cpu"] = stats_json(r.all_cpu);
  j["histogram"] = hist;
  const Coverage& c = r.coverage;
  j["coverage"] = {{"limit_ticks", c.limit},       {"escalation_ticks", c.escalation}, {"adjustments", c.adjustment},
                   {"replans", c.replan},          {"kl_triggers", c.kl},              {"solves_begun", c.begun},
                   {"max_observation_ticks", c.max_obs_ticks}, {"max_observations", c.max_obs},
                   {"non_finite_commands", c.non_finite}};
  return j;
}

std::string write_csv(const std::string& path, const std::vector<TimingTick>& ticks, const std::vector<TimingThrow>& throws) {
  std::ostringstream f;
  f << "throw,profile,method,tick,state,tick_ns,cpu_ns,flags,observations\n";
  for (const auto& t : ticks) {
    const TimingThrow& th = throws[t.throw_index % throws.size()];
    f << t.throw_index << ',' << th.profile << ',' << retro::control::to_string(th.method) << ',' << t.tick << ','
      << state_name(t.state) << ',' << t.ns << ',' << t.cpu_ns << ',' << static_cast<int>(t.flags) << ','
      << static_cast<int>(t.observations) << '\n';
  }
  return retro::tools::write_file_atomically(path, f.str());
}

// ---- the real-time mode ---------------------------------------------------------------------------------------
// The loop's task: one control period of the rig (controller tick + the plant's step to the next period,
// which stands in for the drives' I/O). The controller's own compute time is recorded per tick as in the
// histogram mode; the loop records wake-up latency and the whole task duration.
class RtTask final : public retro::hal::PeriodicTask {
 public:
  RtTask(TimingRig& rig, std::vector<TimingTick>& out) : rig_(rig), out_(out) {}
  retro::hal::TickOutcome tick(retro::hal::Nanoseconds) noexcept override {
    if (!rig_.step()) return retro::hal::TickOutcome::finished;
    if (rig_.controller_ran() && out_.size() < out_.capacity()) out_.push_back(rig_.last());  // never reallocates
    return rig_.done() ? retro::hal::TickOutcome::finished : retro::hal::TickOutcome::running;
  }
  void on_abort() noexcept override { aborted_ = true; }
  bool aborted_ = false;

 private:
  TimingRig& rig_;
  std::vector<TimingTick>& out_;
};

void merge(retro::hal::LoopStats& a, const retro::hal::LoopStats& b) {
  if (b.ticks == 0) return;
  if (a.ticks == 0 || b.latency_min < a.latency_min) a.latency_min = b.latency_min;
  if (a.ticks == 0 || b.latency_max > a.latency_max) a.latency_max = b.latency_max;
  a.ticks += b.ticks;
  a.overruns += b.overruns;
  a.skipped_periods += b.skipped_periods;
  a.latency_sum += b.latency_sum;
  a.tick_max = std::max(a.tick_max, b.tick_max);
  for (std::size_t i = 0; i < a.histogram.size(); ++i) a.histogram[i] += b.histogram[i];
  a.overflow += b.overflow;
}

struct RtArgs {
  double seconds = 60;
  int priority = 80;
  int cpu = -1;
  bool no_mlock = false;
  std::string policy = "skip";
};

int run_rt(const RtArgs& a, const std::vector<TimingThrow>& throws, const std::string& inputs, bool json) {
  retro::hal::RealtimeConfig rc;
  rc.period = retro::hal::from_seconds(throws.front().cfg.controller.control_period_s);
  rc.priority = a.priority;
  rc.cpu = a.cpu;
  rc.lock_memory = !a.no_mlock;
  rc.prefault_stack_bytes = 512 * 1024;
  rc.policy = a.policy == "hold" ? retro::hal::OverrunPolicy::hold : retro::hal::OverrunPolicy::skip;
  rc.max_consecutive_overruns = 1 << 30;  // measure, do not stop
  const auto total_ticks = static_cast<std::uint64_t>(std::llround(a.seconds / (static_cast<double>(rc.period) * 1e-9)));

  std::vector<TimingTick> ticks;
  ticks.reserve(total_ticks + 16);
  retro::hal::LoopStats all{};
  retro::hal::RealtimeSetup setup{};
  std::map<std::string, int> exits;
  std::vector<ThrowRecord> records;
  records.reserve(throws.size() * 4 + 16);
  std::string error;
  int throws_run = 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::thread worker([&] {
    setup = retro::hal::setup_realtime(rc);  // on this thread: SCHED_FIFO, affinity, mlockall, prefault
    TimingRig rig;
    retro::hal::MonotonicClock clock;
    while (all.ticks < total_ticks) {
      const std::size_t i = static_cast<std::size_t>(throws_run) % throws.size();
      // between throws (not inside a period): building the rig allocates
      error = rig.reset(throws[i], static_cast<std::uint32_t>(throws_run));
      if (!error.empty()) return;
      retro::hal::RealtimeConfig c = rc;
      c.max_ticks = total_ticks - all.ticks;
      RtTask task(rig, ticks);
      retro::hal::RealtimeLoop loop(c);
      const retro::hal::LoopExit e = loop.run(task, clock);
      ++exits[retro::hal::to_string(e)];
      merge(all, loop.stats());
      ThrowRecord rec;
      rec.status = rig.end_status();
      rec.steps = rig.steps();
      records.push_back(rec);
      ++throws_run;
    }
  });
  worker.join();
  const double elapsed = wall_s(t0, std::chrono::steady_clock::now());
  if (!error.empty()) {
    std::fprintf(stderr, "retro timing: %s\n", error.c_str());
    return 2;
  }
  const Report r = analyse(ticks);
  // LoopStats keeps 1 us bins up to 2 ms: a percentile in the overflow is reported as ">= 2000"
  auto pct = [&](double f) {
    const retro::hal::Nanoseconds v = all.latency_percentile(f);
    char b[48];
    if (all.latency_percentile(f) >= static_cast<retro::hal::Nanoseconds>(retro::hal::LoopStats::kBins) * 1000)
      std::snprintf(b, sizeof b, ">= %zu (histogram overflow)", retro::hal::LoopStats::kBins);
    else
      std::snprintf(b, sizeof b, "<= %lld", static_cast<long long>(v / 1000));
    return std::string(b);
  };
  if (json) {
    nlohmann::json j = report_json(r);
    j["mode"] = "rt";
    j["inputs"] = inputs;
    j["seconds"] = a.seconds;
    j["wall_s"] = elapsed;
    j["throws"] = throws_run;
    j["setup"] = {{"fifo", setup.fifo}, {"affinity", setup.affinity}, {"memory_locked", setup.memory_locked},
                  {"stack_prefaulted", setup.stack_prefaulted}, {"warning", setup.warning}};
    j["loop"] = {{"ticks", all.ticks}, {"overruns", all.overruns}, {"skipped_periods", all.skipped_periods},
                 {"latency_min_ns", all.latency_min}, {"latency_mean_ns", all.latency_mean()},
                 {"latency_p99_ns", all.latency_percentile(0.99)}, {"latency_p999_ns", all.latency_percentile(0.999)},
                 {"latency_max_ns", all.latency_max}, {"latency_overflow", all.overflow},
                 {"task_max_ns", all.tick_max}};
    j["exits"] = exits;
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("# retro timing --rt: %.1f s (%.1f s wall), period %lld us, %d throws (%s inputs), policy %s\n",
              a.seconds, elapsed, static_cast<long long>(rc.period / 1000), throws_run, inputs.c_str(),
              a.policy.c_str());
  std::printf("# setup: SCHED_FIFO %s (priority %d), mlockall %s, stack prefaulted %s, CPU affinity %s\n",
              setup.fifo ? "granted" : "refused", a.priority, setup.memory_locked ? "granted" : "refused",
              setup.stack_prefaulted ? "yes" : "no",
              a.cpu < 0 ? "not asked" : (setup.affinity ? "granted" : "refused"));
  if (setup.warning[0] != '\0') std::printf("# warning: %s\n", setup.warning);
  // cyclictest's line: T: thread P: priority I: interval C: count Min/Avg/Max latency (us)
  std::printf("T: 0 P:%2d I:%lld C:%8llu Min:%7lld Avg:%7.1f Max:%7lld\n", setup.fifo ? a.priority : 0,
              static_cast<long long>(rc.period / 1000), static_cast<unsigned long long>(all.ticks),
              static_cast<long long>(all.latency_min / 1000), all.latency_mean() * 1e-3,
              static_cast<long long>(all.latency_max / 1000));
  std::printf("wake-up latency (us): min %.1f, avg %.1f, p99 %s, p99.9 %s, max %.1f; %llu wake-ups >= 2 ms\n",
              static_cast<double>(all.latency_min) * 1e-3, all.latency_mean() * 1e-3, pct(0.99).c_str(),
              pct(0.999).c_str(),
              static_cast<double>(all.latency_max) * 1e-3, static_cast<unsigned long long>(all.overflow));
  std::printf("overruns: %llu of %llu ticks ended after the next deadline (%llu periods skipped); longest task "
              "(controller + plant step) %.1f us\n",
              static_cast<unsigned long long>(all.overruns), static_cast<unsigned long long>(all.ticks),
              static_cast<unsigned long long>(all.skipped_periods), static_cast<double>(all.tick_max) * 1e-3);
  std::printf("loop exits:");
  for (const auto& [k, v] : exits) std::printf(" %s %d", k.c_str(), v);
  std::printf("\n\nthe controller tick inside the real-time thread:\n");
  print_tables(r);
  return 0;
}

// ---- equivalence with run_catch -----------------------------------------------------------------------------
int run_equivalence(const std::vector<TimingThrow>& throws) {
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < throws.size(); ++i) {
    const TimingThrow& t = throws[i];
    std::vector<retro::tools::TraceRow> trace;
    (void)retro::tools::run_catch(t.cfg, t.ball_throw, t.seed, t.method, "equivalence", &trace);
    TimingRig rig;
    const std::string err = rig.reset(t, static_cast<std::uint32_t>(i));
    if (!err.empty()) {
      std::fprintf(stderr, "retro timing: throw %zu: %s\n", i, err.c_str());
      return 2;
    }
    std::size_t k = 0;
    while (rig.step()) {
      if (k >= trace.size()) {
        std::printf("throw %zu: the rig ran more ticks than run_catch (%zu)\n", i, trace.size());
        return 2;
      }
      const auto& out = rig.last_output();
      const auto& row = trace[k];
      if (static_cast<int>(out.state) != row.state || out.q_cmd != row.q_cmd) {
        std::printf("throw %zu (%s, %s): tick %zu differs: state %s vs %s\n", i, t.profile.c_str(),
                    retro::control::to_string(t.method), k, retro::control::to_string(out.state),
                    state_name(row.state));
        return 2;
      }
      ++k;
    }
    if (k != trace.size()) {
      std::printf("throw %zu: %zu ticks, run_catch %zu\n", i, k, trace.size());
      return 2;
    }
    total += k;
  }
  std::printf("equivalent: %zu throws, %llu ticks: states and commanded positions identical to run_catch\n",
              throws.size(), static_cast<unsigned long long>(total));
  return 0;
}

// ---- callgrind probe ------------------------------------------------------------------------------------------
// ControllerTask calls its clock right before and right after CatchingController::tick: with g_armed the
// probe clock toggles callgrind's collection there, so that a dump holds exactly one controller tick.
bool g_armed = false;
std::int64_t probe_now() noexcept {
  if (g_armed) CALLGRIND_TOGGLE_COLLECT;
  return 0;
}

// Probes `t`: every planning tick and the first `adjustments` adjusting ticks, or, when `only_ticks` is not
// empty, exactly those ticks (rig step indices, as the replay table's "(throw, tick)" prints them) in
// whatever state they are.
int run_probe(const TimingThrow& t, int adjustments, const std::vector<std::size_t>& only_ticks) {
  // pass 1 (not collected): which ticks plan and adjust (the run is deterministic)
  struct Seen {
    bool ran;
    std::uint8_t state;
  };
  std::vector<Seen> seen;
  TimingRig rig;
  std::string err = rig.reset(t, 0, &probe_now);
  if (!err.empty()) {
    std::fprintf(stderr, "retro timing: %s\n", err.c_str());
    return 2;
  }
  const auto planning = static_cast<std::uint8_t>(ControllerState::planning);
  const auto adjusting = static_cast<std::uint8_t>(ControllerState::adjusting);
  int adj = 0;
  std::size_t last_selected = 0;
  const auto wanted = [&](std::size_t k) {
    return std::find(only_ticks.begin(), only_ticks.end(), k) != only_ticks.end();
  };
  const std::size_t last_wanted = only_ticks.empty() ? 0 : *std::max_element(only_ticks.begin(), only_ticks.end());
  while (rig.step()) {
    seen.push_back({rig.controller_ran(), rig.last().state});
    if (!only_ticks.empty()) {
      if (rig.controller_ran() && wanted(seen.size() - 1)) last_selected = seen.size();
      if (seen.size() > last_wanted) break;
      continue;
    }
    if (rig.controller_ran() && rig.last().state == planning) last_selected = seen.size();
    if (rig.controller_ran() && rig.last().state == adjusting) {
      last_selected = seen.size();
      if (++adj >= adjustments) break;
    }
  }
  // pass 2: the same run, each selected tick collected and dumped on its own
  err = rig.reset(t, 0, &probe_now);
  if (!err.empty()) return 2;
  std::printf("callgrind probe: %s, %s, seed %llu (valgrind: %s)\n", retro::control::to_string(t.method),
              t.profile.c_str(), static_cast<unsigned long long>(t.seed), RETRO_HAVE_CALLGRIND ? "client requests" : "absent");
  for (std::size_t k = 0; k < last_selected; ++k) {
    const bool select = seen[k].ran && (only_ticks.empty() ? (seen[k].state == planning || seen[k].state == adjusting)
                                                           : wanted(k));
    g_armed = select;
    if (!rig.step()) break;
    g_armed = false;
    if (rig.controller_ran() != seen[k].ran || (seen[k].ran && rig.last().state != seen[k].state)) {
      std::fprintf(stderr, "retro timing: probe pass 2 differs from pass 1 at tick %zu\n", k);
      return 2;
    }
    if (select) {
      char label[64];
      std::snprintf(label, sizeof label, "retro-probe %s tick %zu", state_name(seen[k].state), k);
      CALLGRIND_DUMP_STATS_AT(label);
      std::printf("%s\n", label);
    }
  }
  return 0;
}

// ---- re-measuring the slowest ticks ---------------------------------------------------------------------------
// The run is deterministic, the machine is not: the slowest ticks of a run are partly the controller's work
// and partly preemption (other processes, the hypervisor). Re-running a throw repeats exactly the same
// computation at every tick, so the minimum over a few replays of a tick is its own cost. For each state
// the `top` slowest ticks are replayed `replays` times; the state's replayed worst case is the largest of
// these minima.
struct Replayed {
  std::int64_t first_ns = 0;   // the tick's time in the main run
  std::int64_t worst_ns = 0;   // max over the replayed ticks of (min over the replays), steady clock
  std::int64_t worst_cpu_ns = 0;  // the same tick's min thread CPU time
  std::uint32_t throw_index = 0, tick = 0;
  int ticks = 0;               // ticks replayed for this state
};

std::array<Replayed, kStates> replay_slowest(const std::vector<TimingTick>& ticks, const std::vector<TimingThrow>& list,
                                             int top, int replays) {
  std::array<Replayed, kStates> out{};
  struct Slot {
    std::uint32_t tick;
    int state;
    std::int64_t first_ns, min_ns, min_cpu;
  };
  std::map<std::uint32_t, std::vector<Slot>> by_throw;
  std::array<std::vector<TimingTick>, kStates> per;
  for (const auto& t : ticks) per[static_cast<std::size_t>(t.state < kStates ? t.state : kStates - 1)].push_back(t);
  for (int s = 0; s < kStates; ++s) {
    auto& v = per[static_cast<std::size_t>(s)];
    const std::size_t k = std::min<std::size_t>(v.size(), static_cast<std::size_t>(top));
    std::partial_sort(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end(),
                      [](const TimingTick& a, const TimingTick& b) { return a.ns > b.ns; });
    for (std::size_t i = 0; i < k; ++i)
      by_throw[v[i].throw_index].push_back({v[i].tick, s, v[i].ns, INT64_MAX, INT64_MAX});
    out[static_cast<std::size_t>(s)].ticks = static_cast<int>(k);
  }
  TimingRig rig;
  for (auto& [ti, slots] : by_throw) {
    for (int r = 0; r < replays; ++r) {
      if (!rig.reset(list[ti], ti).empty()) break;
      while (rig.step()) {
        if (!rig.controller_ran()) continue;
        for (auto& sl : slots)
          if (sl.tick == rig.last().tick) {
            sl.min_ns = std::min(sl.min_ns, rig.last().ns);
            sl.min_cpu = std::min(sl.min_cpu, rig.last().cpu_ns);
          }
      }
    }
    for (const auto& sl : slots) {
      Replayed& o = out[static_cast<std::size_t>(sl.state)];
      if (sl.min_ns != INT64_MAX && sl.min_ns > o.worst_ns) {
        o.worst_ns = sl.min_ns;
        o.worst_cpu_ns = sl.min_cpu;
        o.first_ns = sl.first_ns;
        o.throw_index = ti;
        o.tick = sl.tick;
      }
    }
  }
  return out;
}

void print_replayed(const std::array<Replayed, kStates>& rp, int top, int replays) {
  std::printf("\nworst tick re-measured: the %d slowest ticks of each state, each replayed %d times (min of the "
              "replays; deterministic runs repeat the same work)\n", top, replays);
  std::printf("%-11s %14s %16s %14s  %s\n", "state", "first_run_us", "replayed_max_us", "its_cpu_us", "at (throw, tick)");
  for (int s = 0; s < kStates; ++s) {
    const Replayed& r = rp[static_cast<std::size_t>(s)];
    if (r.ticks == 0) continue;
    std::printf("%-11s %14s %16s %14s  (%u, %u)\n", state_name(s), us(r.first_ns).c_str(), us(r.worst_ns).c_str(),
                us(r.worst_cpu_ns).c_str(), r.throw_index, r.tick);
  }
}

int run_timing(int argc, char** argv) {
  CLI::App app{"Worst-case timing of the control tick: per-state histogram, real-time loop latency", "retro timing"};
  std::string config_path, method_name, inputs = "worst", csv_path;
  int throws = 400;
  std::uint64_t seed = 1;
  bool json = false, rt = false, equivalence = false, probe = false, progress = false;
  int probe_adjustments = 8;
  int probe_throw = -1;
  std::vector<std::size_t> probe_ticks;
  int replay_top = 10, replays = 3;
  RtArgs ra;
  app.add_option("--config", config_path, "YAML config (defaults built in, as retro sim)")->check(CLI::ExistingFile);
  app.add_option("--throws", throws, "number of throws (each about 1000 to 2500 ticks)")->check(CLI::Range(1, 1000000));
  app.add_option("--seed", seed, "seed of the throw generator; throw i runs with seed + i");
  app.add_option("--inputs", inputs, "worst (default: perturbed, re-timed, saturating, ill-conditioned) or nominal")
      ->check(CLI::IsMember({"worst", "nominal"}));
  app.add_option("--method", method_name, "only this method (default: the methods in turn)");
  app.add_option("--csv", csv_path, "write every controller tick (throw, profile, method, tick, state, ns, flags)");
  app.add_flag("--json", json, "print one JSON document instead of the tables");
  app.add_flag("--progress", progress,
               "progress line on stderr (throws done/total, rate, time left) even when stderr is not a terminal");
  app.add_option("--replay-top", replay_top, "re-measure the N slowest ticks of each state (0: do not)")
      ->check(CLI::Range(0, 10000));
  app.add_option("--replays", replays, "replays per re-measured tick (the minimum is kept)")->check(CLI::Range(1, 100));
  app.add_flag("--rt", rt, "run the ticks in a periodic real-time thread (RealtimeLoop) and report wake-up latency");
  app.add_option("--rt-seconds", ra.seconds, "duration of the --rt run, s")->check(CLI::Range(0.01, 86400.0));
  app.add_option("--priority", ra.priority, "SCHED_FIFO priority of the --rt thread (0: leave the scheduler)")
      ->check(CLI::Range(0, 99));
  app.add_option("--cpu", ra.cpu, "pin the --rt thread to this CPU (-1: no affinity)");
  app.add_flag("--no-mlock", ra.no_mlock, "do not mlockall in --rt");
  app.add_option("--policy", ra.policy, "overrun policy of --rt: skip or hold")->check(CLI::IsMember({"skip", "hold"}));
  app.add_flag("--check-equivalence", equivalence, "compare the rig with run_catch (retro sim) tick by tick");
  app.add_flag("--probe", probe, "callgrind probe: the default throw, each planning and adjusting tick dumped alone");
  app.add_option("--probe-adjustments", probe_adjustments, "--probe: stop after this many adjusting ticks")
      ->check(CLI::Range(1, 1000));
  app.add_option("--probe-throw", probe_throw,
                 "--probe: throw I of the --inputs/--seed/--method list instead of the default throw (e.g. a worst "
                 "tick's throw from the replay table)")
      ->check(CLI::Range(0, 999999));
  app.add_option("--probe-tick", probe_ticks, "--probe: dump exactly these ticks (the replay table's tick index)");
  CLI11_PARSE(app, argc, argv);

  retro::tools::CatchConfig cfg = retro::tools::default_catch_config();
  if (!config_path.empty()) {
    const std::string err = retro::tools::load_catch_config(config_path, cfg);
    if (!err.empty()) {
      std::fprintf(stderr, "retro timing: %s\n", err.c_str());
      return 1;
    }
  }
  std::optional<retro::control::Method> only;
  if (!method_name.empty()) {
    only = retro::tools::parse_method(method_name);
    if (!only) {
      std::fprintf(stderr, "retro timing: --method: unknown method '%s'\n", method_name.c_str());
      return 1;
    }
  }
  if (probe) {
    TimingThrow t;
    if (probe_throw >= 0) {
      // the same list the timing run made: throw i depends only on the seed, the inputs and i
      t = retro::tools::make_timing_throws(cfg, inputs == "worst", probe_throw + 1, seed, only).back();
    } else {
      t.profile = "default throw";
      t.cfg = cfg;
      t.ball_throw = cfg.default_throw;
      t.seed = cfg.seed;
      t.method = only ? *only : cfg.controller.method;
    }
    return run_probe(t, probe_adjustments, probe_ticks);
  }
  const bool worst = inputs == "worst";
  const std::vector<TimingThrow> list = retro::tools::make_timing_throws(cfg, worst, throws, seed, only);
  if (equivalence) return run_equivalence(list);
  if (rt) return run_rt(ra, list, inputs, json);

  std::vector<TimingTick> ticks;
  ticks.reserve(static_cast<std::size_t>(throws) * 2600);
  std::vector<ThrowRecord> records;
  records.reserve(list.size());
  std::uint64_t steps = 0;
  TimingRig rig;
  retro::tools::ProgressLine line("retro timing", "throws", list.size(), progress);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < list.size(); ++i) {
    line.update(i);  // between throws: the drawing is never inside a timed tick
    const std::string err = rig.reset(list[i], static_cast<std::uint32_t>(i));
    if (!err.empty()) {
      std::fprintf(stderr, "retro timing: throw %zu: %s\n", i, err.c_str());
      return 2;
    }
    ThrowRecord rec;
    rec.profile = list[i].profile;
    rec.method = retro::control::to_string(list[i].method);
    while (rig.step()) {
      ++rec.steps;
      if (rig.controller_ran()) {
        ticks.push_back(rig.last());
        ++rec.controller_ticks;
      }
    }
    rec.status = rig.end_status();
    rec.end_state = retro::control::to_string(rig.state());
    steps += rec.steps;
    records.push_back(rec);
  }
  const double elapsed = wall_s(t0, std::chrono::steady_clock::now());
  line.finish(list.size());
  if (!csv_path.empty()) {
    const std::string err = write_csv(csv_path, ticks, list);
    if (!err.empty()) {
      std::fprintf(stderr, "retro timing: %s\n", err.c_str());
      return 2;
    }
  }
  const Report r = analyse(ticks);
  const auto t1 = std::chrono::steady_clock::now();
  const auto rp = replay_top > 0 ? replay_slowest(ticks, list, replay_top, replays) : std::array<Replayed, kStates>{};
  const double replay_s = wall_s(t1, std::chrono::steady_clock::now());
  if (json) {
    nlohmann::json j = report_json(r);
    j["mode"] = "histogram";
    nlohmann::json jr = nlohmann::json::object();
    for (int s = 0; s < kStates; ++s) {
      const Replayed& x = rp[static_cast<std::size_t>(s)];
      jr[state_name(s)] = {{"ticks", x.ticks}, {"first_ns", x.first_ns}, {"worst_ns", x.worst_ns},
                           {"worst_cpu_ns", x.worst_cpu_ns}, {"throw", x.throw_index}, {"tick", x.tick}};
    }
    j["replayed"] = jr;
    j["replay_s"] = replay_s;
    j["inputs"] = inputs;
    j["seed"] = seed;
    j["wall_s"] = elapsed;
    j["steps"] = steps;
    j["ticks"] = ticks.size();
    nlohmann::json per = nlohmann::json::array();
    for (const auto& t : records)
      per.push_back({{"profile", t.profile}, {"method", t.method}, {"status", t.status}, {"end_state", t.end_state},
                     {"steps", t.steps}, {"controller_ticks", t.controller_ticks}});
    j["throws"] = per;
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("retro timing: %zu throws (%s inputs, seed %llu), %zu controller ticks (%llu periods) in %.1f s wall "
              "(plant included; %.1f us per period)\n\n",
              list.size(), inputs.c_str(), static_cast<unsigned long long>(seed), ticks.size(),
              static_cast<unsigned long long>(steps), elapsed, steps ? elapsed * 1e6 / static_cast<double>(steps) : 0.0);
  print_tables(r);
  print_histogram(r);
  print_coverage(r.coverage, records);
  if (replay_top > 0) {
    print_replayed(rp, replay_top, replays);
    std::printf("(re-measuring took %.1f s wall)\n", replay_s);
  }
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(timing, "Worst-case timing of the control tick (per-state histogram, --rt latency, --probe)",
                   run_timing)
