// `retro timing`: the harness runs and reports a sane structure on a few throws. Nothing here
// looks at a time value beyond its structure (order statistics ordered, histograms summing to the counts):
// timing is reported, never asserted (docs/verification.md).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "../tools/tool_run.hpp"

namespace {

using retro_tools_test::run_tool;

const char* const kStates[] = {"idle",      "tracking",   "planning", "executing", "adjusting",
                               "catching", "retreating", "finished", "safe_stop"};

nlohmann::json run_json(const std::string& args) {
  const auto r = run_tool("timing " + args, /*drop_stderr=*/true);
  EXPECT_EQ(r.status, 0) << r.out;
  return nlohmann::json::parse(r.out);
}

void expect_ordered(const nlohmann::json& s, const std::string& name, bool cpu = false) {
  if (s["count"].get<std::uint64_t>() == 0) return;
  const auto mn = s["min_ns"].get<std::int64_t>(), med = s["median_ns"].get<std::int64_t>(),
             p99 = s["p99_ns"].get<std::int64_t>(), p999 = s["p999_ns"].get<std::int64_t>(),
             mx = s["max_ns"].get<std::int64_t>();
  if (cpu) {
    EXPECT_GE(mn, 0) << name;  // thread CPU time: the clock's granularity may give 0
  } else {
    EXPECT_GT(mn, 0) << name;
  }
  EXPECT_LE(mn, med) << name;
  EXPECT_LE(med, p99) << name;
  EXPECT_LE(p99, p999) << name;
  EXPECT_LE(p999, mx) << name;
  EXPECT_TRUE(std::isfinite(s["mean_ns"].get<double>())) << name;
}

// 16 worst-case throws: every method (4) meets every profile (shift, burst, stiff, hard).
TEST(TimingHarness, WorstInputsCoverEveryStateAndCountsAddUp) {
  const auto j = run_json("--throws 16 --seed 3 --json");
  ASSERT_EQ(j["mode"], "histogram");
  const auto ticks = j["ticks"].get<std::uint64_t>();
  ASSERT_GT(ticks, 12u * 500u);
  // every state a throw passes through was seen
  for (const char* s : {"idle", "tracking", "planning", "executing", "adjusting", "catching", "retreating"})
    EXPECT_GT(j["states"][s]["count"].get<std::uint64_t>(), 0u) << s;
  // the per-state counts, the histograms and the per-throw counts all add up to the ticks
  std::uint64_t sum = 0;
  for (const char* s : kStates) {
    const auto n = j["states"][s]["count"].get<std::uint64_t>();
    sum += n;
    std::uint64_t h = 0;
    for (const auto& c : j["histogram"][s]) h += c.get<std::uint64_t>();
    EXPECT_EQ(h, n) << s;
    expect_ordered(j["states"][s], s);
    EXPECT_EQ(j["states_cpu"][s]["count"].get<std::uint64_t>(), n) << s;
    // the slowest ticks were re-measured by replaying their throws (10 per state by default)
    EXPECT_EQ(j["replayed"][s]["ticks"].get<std::uint64_t>(), std::min<std::uint64_t>(n, 10)) << s;
    if (n > 0) {
      EXPECT_GT(j["replayed"][s]["worst_ns"].get<std::int64_t>(), 0) << s;
    }
    expect_ordered(j["states_cpu"][s], s, true);
  }
  EXPECT_EQ(sum, ticks);
  EXPECT_EQ(j["all"]["count"].get<std::uint64_t>(), ticks);
  expect_ordered(j["all"], "all");
  std::uint64_t per_throw = 0, steps = 0;
  ASSERT_EQ(j["throws"].size(), 16u);
  for (const auto& t : j["throws"]) {
    per_throw += t["controller_ticks"].get<std::uint64_t>();
    steps += t["steps"].get<std::uint64_t>();
    EXPECT_LE(t["controller_ticks"].get<std::uint64_t>(), t["steps"].get<std::uint64_t>());
  }
  EXPECT_EQ(per_throw, ticks);
  EXPECT_EQ(steps, j["steps"].get<std::uint64_t>());
  // the worst-case inputs did what they are for, and no command was ever non-finite
  const auto& c = j["coverage"];
  EXPECT_EQ(c["non_finite_commands"].get<std::uint64_t>(), 0u);
  EXPECT_GT(c["adjustments"].get<std::uint64_t>(), 0u);
  EXPECT_GT(c["replans"].get<std::uint64_t>(), 0u);
  EXPECT_GT(c["kl_triggers"].get<std::uint64_t>(), 0u);
  EXPECT_GT(c["solves_begun"].get<std::uint64_t>(), 12u);
  EXPECT_GT(c["limit_ticks"].get<std::uint64_t>(), 0u);
  EXPECT_GT(c["escalation_ticks"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(c["max_observations"].get<int>(), 8);  // the burst profile fills kMaxObservationsPerTick
}

TEST(TimingHarness, NominalInputsAndCsv) {
  const std::string csv = ::testing::TempDir() + "retro_timing_ticks.csv";
  std::remove(csv.c_str());
  const auto j = run_json("--inputs nominal --throws 5 --json --csv " + csv);
  EXPECT_EQ(j["inputs"], "nominal");
  EXPECT_EQ(j["coverage"]["non_finite_commands"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["throws"][0]["method"], "oracle");
  const auto lines = retro_tools_test::lines_of(retro_tools_test::read_file(csv));
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], "throw,profile,method,tick,state,tick_ns,cpu_ns,flags,observations");
  EXPECT_EQ(lines.size() - 1, j["ticks"].get<std::size_t>());
}

// The rig reproduces run_catch (retro sim) tick by tick: same states, same commanded positions.
TEST(TimingHarness, RigEqualsRetroSimTickByTick) {
  for (const std::string args : {"--throws 4", "--inputs nominal --throws 5"}) {
    const auto r = run_tool("timing --check-equivalence " + args);
    EXPECT_EQ(r.status, 0) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("equivalent:"), std::string::npos) << r.out;
  }
}

// The periodic real-time thread: one second; SCHED_FIFO / mlockall may be refused (a warning, not a failure).
TEST(TimingHarness, RealtimeModeReportsLatencyAndOverruns) {
  const auto j = run_json("--rt --rt-seconds 1 --throws 2 --json");
  EXPECT_EQ(j["mode"], "rt");
  const auto& loop = j["loop"];
  EXPECT_EQ(loop["ticks"].get<std::uint64_t>(), 1000u);
  EXPECT_LE(loop["latency_min_ns"].get<std::int64_t>(), loop["latency_max_ns"].get<std::int64_t>());
  EXPECT_LE(loop["latency_p99_ns"].get<std::int64_t>(), loop["latency_p999_ns"].get<std::int64_t>());
  EXPECT_LE(loop["overruns"].get<std::uint64_t>(), 1000u);
  EXPECT_TRUE(j["setup"]["stack_prefaulted"].get<bool>());
  EXPECT_GT(j["all"]["count"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["coverage"]["non_finite_commands"].get<std::uint64_t>(), 0u);
}

TEST(TimingHarness, BadInputExitsOne) {
  EXPECT_EQ(run_tool("timing --method nonsense").status, 1);
  EXPECT_NE(run_tool("timing --inputs bogus").status, 0);
}

}  // namespace
