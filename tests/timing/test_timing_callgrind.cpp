// Instruction counts of fixed controller ticks under callgrind: repeatable on a noisy machine,
// unlike time. `retro timing --probe` runs the default throw (default config, RETRO sensitivity form) twice;
// in the second, deterministic, pass it toggles callgrind's collection around CatchingController::tick
// (through ControllerTask's clock hook) for every planning tick and the first 8 adjusting ticks, and dumps
// each such tick on its own. This test reads the dumps and asserts each tick's instruction count (Ir)
// against a recorded bound: the measurement x ~1.2. Release binary only (label long; the bound is of the
// Release build of this compiler).
//
// Reproduce (docs/verification.md):
//   mkdir -p /tmp/cg && valgrind --tool=callgrind --collect-atstart=no --callgrind-out-file=/tmp/cg/cg.out
//       build-timing/host_tools/retro timing --probe        (one command line)
//   grep -H -e '^desc: Trigger' -e '^totals:' /tmp/cg/cg.out*
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

// The recorded counts (Release, GCC 12, -O2, RETRO_BENCH_NATIVE=OFF, valgrind 3.19; two runs give
// identical counts, tick by tick) of the most expensive planning tick and the most expensive of the first
// 8 adjusting ticks of the default throw. The figures with the current code and their command:
// docs/verification.md, "Instruction counts". A count far below its bound is fine: the bound is there to
// catch growth (a regression that brings back more or dearer ticks).
// Bound = measured x 1.2 (a change of the controller's work by more than 20 % fails here; then re-measure
// with the command above, and say why in the commit).
constexpr std::uint64_t kPlanningMeasured = 3'123'049;
constexpr std::uint64_t kAdjustingMeasured = 776'427;
constexpr std::uint64_t kPlanningTotalMeasured = 73'814'526;
constexpr std::uint64_t bound(std::uint64_t measured) { return measured + measured / 5; }

struct Dump {
  std::string state;
  int tick = -1;
  std::uint64_t ir = 0;
};

std::vector<Dump> read_dumps(const std::filesystem::path& dir) {
  std::vector<Dump> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    std::ifstream f(e.path());
    Dump d;
    bool probe = false;
    for (std::string line; std::getline(f, line);) {
      const std::string key = "desc: Trigger: Client Request: retro-probe ";
      if (line.rfind(key, 0) == 0) {
        std::istringstream s(line.substr(key.size()));
        std::string word;
        s >> d.state >> word >> d.tick;
        probe = true;
      } else if (line.rfind("totals:", 0) == 0 || line.rfind("summary:", 0) == 0) {
        d.ir = std::stoull(line.substr(line.find(':') + 1));
      }
    }
    if (probe) out.push_back(d);
  }
  std::sort(out.begin(), out.end(), [](const Dump& a, const Dump& b) { return a.tick < b.tick; });
  return out;
}

// Runs `retro timing --probe <probe_args>` under callgrind into a fresh directory `name` and returns the
// command line (for failure messages); `ok` says whether it exited with status 0.
std::string run_probe(const std::string& name, const std::string& probe_args, std::filesystem::path& dir, bool& ok) {
  dir = std::filesystem::path(::testing::TempDir()) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string cmd = std::string(RETRO_VALGRIND) + " --tool=callgrind --collect-atstart=no --callgrind-out-file=" +
                          (dir / "cg.out").string() + " " + RETRO_BIN + " timing --probe" + probe_args + " > " +
                          (dir / "probe.txt").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  ok = WIFEXITED(rc) && WEXITSTATUS(rc) == 0;
  return cmd;
}

TEST(TimingCallgrind, ControllerTickInstructionCountsStayBelowTheRecordedBound) {
  std::filesystem::path dir;
  bool ok = false;
  const std::string cmd = run_probe("retro_timing_callgrind", "", dir, ok);
  ASSERT_TRUE(ok) << cmd;
  const std::vector<Dump> dumps = read_dumps(dir);
  std::uint64_t planning_max = 0, adjusting_max = 0, planning_total = 0;
  int planning = 0, adjusting = 0;
  for (const auto& d : dumps) {
    ASSERT_GT(d.ir, 0u) << d.state << " tick " << d.tick;
    if (d.state == "planning") {
      ++planning;
      planning_total += d.ir;
      planning_max = std::max(planning_max, d.ir);
    } else if (d.state == "adjusting") {
      ++adjusting;
      adjusting_max = std::max(adjusting_max, d.ir);
    }
  }
  std::printf("callgrind: %d planning ticks (max %llu Ir, total %llu), %d adjusting ticks (max %llu Ir)\n", planning,
              static_cast<unsigned long long>(planning_max), static_cast<unsigned long long>(planning_total), adjusting,
              static_cast<unsigned long long>(adjusting_max));
  RecordProperty("planning_max_ir", std::to_string(planning_max));
  RecordProperty("planning_total_ir", std::to_string(planning_total));
  RecordProperty("adjusting_max_ir", std::to_string(adjusting_max));
  ASSERT_GT(planning, 10);  // the first solve runs in plan_max_ticks = 60 slices (fewer if it converged)
  ASSERT_GE(adjusting, 1);
  EXPECT_LE(planning_max, bound(kPlanningMeasured));
  EXPECT_LE(adjusting_max, bound(kAdjustingMeasured));
  EXPECT_LE(planning_total, bound(kPlanningTotalMeasured));
}

// The worst-case profiles (docs/verification.md, "10^6 controller ticks"): the ticks that the 10^6-tick
// run `retro timing --throws 880 --seed 1` re-measured as its two dearest, probed alone with
// `--probe --throws 880 --seed 1 --probe-throw I --probe-tick K`. Recorded with GCC 12 and valgrind 3.19
// (two runs identical):
//   planning  (throw 536: multi-run DDP, stiff; tick 186)                       3,552,410 Ir
//   planning  (throw 536, tick 198: the dearest of its 34 planning and 15 adjusting ticks, all probed
//             with --probe-throw 536 --probe-adjustments 50; the replay had picked tick 186)  4,551,673 Ir
//   catching  (throw 356: multi-run DDP, burst; tick 548, executing -> catching) 4,176,130 Ir
// Only the planning tick is asserted: it is 9 s under valgrind, the catching tick 135 s (548 ticks of
// multi-run DDP, twice), too long for every CI run; the catching, executing (88, 326): 3,315,896 Ir and
// adjusting (229, 404): 3,212,071 Ir figures are measured (docs/verification.md), not asserted.
struct WorstTick {
  const char* state;
  int throw_index, tick;
  std::uint64_t measured;
};
constexpr WorstTick kWorstTicks[] = {{"planning", 536, 198, 4'551'673}};

TEST(TimingCallgrind, WorstCaseProfileTicksStayBelowTheRecordedBound) {
  for (const WorstTick& w : kWorstTicks) {
    std::filesystem::path dir;
    bool ok = false;
    const std::string cmd = run_probe("retro_timing_callgrind_" + std::string(w.state),
                                      " --throws 880 --seed 1 --probe-throw " + std::to_string(w.throw_index) +
                                          " --probe-tick " + std::to_string(w.tick),
                                      dir, ok);
    ASSERT_TRUE(ok) << cmd;
    const std::vector<Dump> dumps = read_dumps(dir);
    ASSERT_EQ(dumps.size(), 1u) << cmd;  // exactly the tick asked for, in the state the timing run saw
    EXPECT_EQ(dumps[0].state, w.state);
    EXPECT_EQ(dumps[0].tick, w.tick);
    std::printf("callgrind: worst-case %s tick (throw %d, tick %d): %llu Ir (recorded %llu, bound %llu)\n", w.state,
                w.throw_index, w.tick, static_cast<unsigned long long>(dumps[0].ir),
                static_cast<unsigned long long>(w.measured), static_cast<unsigned long long>(bound(w.measured)));
    EXPECT_LE(dumps[0].ir, bound(w.measured)) << w.state;
  }
}

}  // namespace
