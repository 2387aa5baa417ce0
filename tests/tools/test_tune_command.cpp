// End-to-end tests of `retro tune`: the written YAML loads as a config, and its score is reproduced by an
// independent `retro sweep` of the same throws with that config (caught count and mean regret); the
// best is the best of the evaluations printed; bad arguments exit 1 without writing the output.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "tool_run.hpp"

namespace {

using namespace retro_tools_test;

TEST(TuneCommand, BestConfigReproducesItsScoreInASweep) {
  const std::string yaml = tmp_path("tune_best.yaml"), table = tmp_path("tune_check.csv");
  std::remove(yaml.c_str());
  const ToolRun r = run_tool("tune --throws 3 --seed 4 --params kl_threshold,velocity_weight --evaluations 5 --jobs 2 --json -o " + yaml, true);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 6u) << r.out;  // 5 evaluations + the result
  const auto best = nlohmann::json::parse(lines.back());
  ASSERT_TRUE(best["best"].get<bool>());
  EXPECT_EQ(best["evaluations"].get<int>(), 5);
  for (std::size_t i = 0; i + 1 < lines.size(); ++i)
    EXPECT_LE(nlohmann::json::parse(lines[i])["score"].get<double>(), best["score"].get<double>());
  const std::string text = read_file(yaml);
  EXPECT_NE(text.find("kl_threshold:"), std::string::npos) << text;
  EXPECT_NE(text.find("velocity:"), std::string::npos) << text;
  EXPECT_FALSE(exists(yaml + ".tmp"));
  // the same throws with the written config, run by retro sweep
  const ToolRun s = run_tool("sweep --throws 3 --seed 4 --methods retro_sensitivity,oracle --config " + yaml + " -o " + table);
  ASSERT_EQ(s.status, 0) << s.out;
  const auto rows = lines_of(read_file(table));
  const auto header = split(rows[0]);
  std::size_t c_method = 0, c_caught = 0, c_regret = 0;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "method") c_method = i;
    if (header[i] == "caught") c_caught = i;
    if (header[i] == "regret") c_regret = i;
  }
  int caught = 0, n = 0;
  double regret = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto f = split(rows[i]);
    if (f[c_method] != "retro_sensitivity") continue;
    caught += f[c_caught] == "1" ? 1 : 0;
    regret += std::stod(f[c_regret]);
    ++n;
  }
  ASSERT_EQ(n, 3);
  EXPECT_EQ(caught, best["caught"].get<int>());
  EXPECT_NEAR(regret / n, best["mean_regret"].get<double>(), 1e-9 * (1 + std::abs(regret / n)));
  EXPECT_NEAR(static_cast<double>(caught) / n - 1e-4 * regret / n, best["score"].get<double>(), 1e-9);
}

TEST(TuneCommand, BadArgumentsExitOneAndLeaveTheOutput) {
  const std::string yaml = tmp_path("tune_keep.yaml"), cfg = tmp_path("tune_bad.yaml");
  write_file(yaml, "keep");
  write_file(cfg, "planner:\n  retro_paper:\n    eta: -1\n");
  struct Case {
    std::string args, message;
  };
  for (const Case& c : {Case{"--params kl_threshold,nonsense", "--params: unknown parameter 'nonsense'"},
                        Case{"--method nonsense", "--method: unknown method 'nonsense'"},
                        Case{"--algorithm nonsense", "--algorithm: unknown algorithm 'nonsense'"},
                        Case{"--config " + cfg, cfg + ":3:"}, Case{"--config " + cfg, "planner.retro_paper.eta"}}) {
    const ToolRun r = run_tool("tune --throws 1 --evaluations 1 " + c.args + " -o " + yaml);
    EXPECT_EQ(r.status, 1) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << "\n" << r.out;
    EXPECT_EQ(read_file(yaml), "keep");
  }
  const ToolRun h = run_tool("tune --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("planner.weights.velocity"), std::string::npos) << h.out;
}

}  // namespace
