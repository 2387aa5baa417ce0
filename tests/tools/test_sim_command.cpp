// End-to-end tests of `retro sim`: the README's main-job command catches the default throw and writes
// its trace and plot; the documented default config equals the built-in defaults; bad input exits 1
// with a message naming the file, line and field.
#include <gtest/gtest.h>

#include "tool_run.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using retro_tools_test::run_tool;
using SimRun = retro_tools_test::ToolRun;

SimRun run(const std::string& args) { return run_tool("sim " + args); }

std::string tmp(const std::string& name) { return ::testing::TempDir() + "retro_sim_" + name; }

// The README's main job: the default config and throw, RETRO sensitivity form, on the CVODE plant.
TEST(SimCommand, MainJobCatchesAndWritesTraceAndPlot) {
  const std::string png = tmp("catch.png"), csv = tmp("catch.csv");
  std::remove(png.c_str());
  std::remove(csv.c_str());
  const SimRun r = run("--json --plot " + png + " --trace " + csv);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
  for (const char* key : {"scenario", "method", "caught", "miss_distance_m", "intercept_time_s", "adjustments",
                          "replans", "tick_us_median", "tick_us_max", "regret", "status"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
  EXPECT_LT(j["miss_distance_m"].get<double>(), 0.04);
  EXPECT_EQ(j["method"], "retro_sensitivity");
  // the PNG signature and a CSV with a header and many rows
  std::ifstream f(png, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  std::ifstream c(csv);
  std::string header;
  std::getline(c, header);
  EXPECT_EQ(header.rfind("t_s,state,tick_us,q1", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(c, line);) ++rows;
  EXPECT_GT(rows, 500);
}

TEST(SimCommand, DefaultConfigFileEqualsBuiltInDefaults) {
  const SimRun a = run("--json");
  const SimRun b = run("--json --config " + std::string(RETRO_SOURCE_DIR) + "/host_tools/configs/default.yaml");
  ASSERT_EQ(a.status, 0) << a.out;
  ASSERT_EQ(b.status, 0) << b.out;
  auto ja = nlohmann::json::parse(a.out.substr(0, a.out.find('\n')));
  auto jb = nlohmann::json::parse(b.out.substr(0, b.out.find('\n')));
  // timing differs between runs; everything else is deterministic
  for (auto* j : {&ja, &jb})
    for (const char* k : {"tick_us_median", "tick_us_max", "compute_ms_total"}) j->erase(k);
  EXPECT_EQ(ja.dump(), jb.dump());
}

TEST(SimCommand, BadInputNamesFileLineAndField) {
  const std::string cfg = tmp("bad.yaml");
  {
    std::ofstream f(cfg);
    f << "controller:\n  kl_threshold: -3\n";
  }
  SimRun r = run("--config " + cfg);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find(cfg + ":2:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("controller.kl_threshold"), std::string::npos) << r.out;
  {
    std::ofstream f(cfg);
    f << "planner:\n  weights:\n    positon: 3\n";
  }
  r = run("--config " + cfg);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("planner.weights.positon: unknown field"), std::string::npos) << r.out;
  {
    std::ofstream f(cfg);
    f << "camera: [1, 2\n";
  }
  r = run("--config " + cfg);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find(cfg + ":"), std::string::npos) << r.out;
  r = run("--method nonsense");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--method"), std::string::npos) << r.out;
  // A CAN interface that does not exist: a clear status, nothing run (the catch over vcan0 itself runs
  // in the QEMU VM, CatchOverSocketCan in tests/can).
  r = run("--can-interface nosuchcan0");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("invalid_argument: nosuchcan0: no_such_interface"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("CAUGHT"), std::string::npos) << r.out;
}

}  // namespace
