// End-to-end tests of `retro plot`: the trace figure from a `retro sim --trace` CSV (old traces without
// the meta lines too), the sweep figures with the counts taken from the table, and malformed input
// (exit 1 naming the file, line and field, no PNG written).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "tool_run.hpp"

namespace {

using namespace retro_tools_test;

TEST(PlotCommand, TraceFigureFromASimTrace) {
  const std::string csv = tmp_path("plot_trace.csv"), png = tmp_path("plot_trace.png"), old_csv = tmp_path("plot_old.csv"),
                    old_png = tmp_path("plot_old.png");
  for (const auto& p : {png, old_png}) std::remove(p.c_str());
  ASSERT_EQ(run_tool("sim --method warm_start_mpc --trace " + csv).status, 0);
  ToolRun r = run_tool("plot " + csv + " -o " + png);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(is_png(png));
  EXPECT_NE(r.out.find("warm_start_mpc"), std::string::npos) << r.out;  // the method, from the meta lines
  std::size_t rows = 0;  // data rows of the trace: the ticks the figure shows
  for (const auto& l : lines_of(read_file(csv))) rows += (!l.empty() && l[0] != '#' && l[0] != 't') ? 1 : 0;
  EXPECT_GT(rows, 500u);  // the run lasts until the ball lands at least (> 0.5 s at 1 kHz)
  EXPECT_NE(r.out.find("trace: " + std::to_string(rows) + " ticks"), std::string::npos) << r.out;
  for (const char* suffix : {".tmp", ".gp.tmp", ".data.tmp"}) EXPECT_FALSE(exists(png + suffix)) << suffix;
  // a trace without the meta lines (the format before them) still plots
  std::string old;
  for (const auto& l : lines_of(read_file(csv)))
    if (l.empty() || l[0] != '#') old += l + "\n";
  write_file(old_csv, old);
  r = run_tool("plot " + old_csv + " -o " + old_png);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(is_png(old_png));
  EXPECT_NE(r.out.find("method not recorded"), std::string::npos) << r.out;
}

TEST(PlotCommand, SweepFiguresWithTheTablesCounts) {
  const std::string csv = tmp_path("plot_sweep.csv"), prefix = tmp_path("plot_sweep");
  for (const char* s : {"-success.png", "-compute.png", "-vs-eta.png", "-vs-kl_threshold.png"})
    std::remove((prefix + s).c_str());
  ASSERT_EQ(run_tool("sweep --throws 2 --methods oracle,retro_paper --eta 0.5,4 -o " + csv).status, 0);
  const ToolRun r = run_tool("plot " + csv + " -o " + prefix);
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* s : {"-success.png", "-compute.png", "-vs-eta.png"}) EXPECT_TRUE(is_png(prefix + s)) << s;
  EXPECT_FALSE(exists(prefix + "-vs-kl_threshold.png"));  // not swept
  // the plotted counts are the table's
  const auto lines = table_lines(csv);
  const auto header = split(lines[0]);
  std::size_t c_method = 0, c_caught = 0;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "method") c_method = i;
    if (header[i] == "caught") c_caught = i;
  }
  std::map<std::string, std::pair<int, int>> count;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto f = split(lines[i]);
    count[f[c_method]].first += f[c_caught] == "1" ? 1 : 0;
    count[f[c_method]].second += 1;
  }
  ASSERT_EQ(count.size(), 2u);
  for (const auto& [m, c] : count) {
    EXPECT_EQ(c.second, 4);
    const std::string expect = m + ": caught " + std::to_string(c.first) + " of " + std::to_string(c.second);
    EXPECT_NE(r.out.find(expect), std::string::npos) << expect << "\n" << r.out;
  }
  // without oracle rows there is no regret: the parameter figure has the success panel only
  const std::string no_oracle = tmp_path("plot_no_oracle.csv"), prefix2 = tmp_path("plot_no_oracle");
  ASSERT_EQ(run_tool("sweep --throws 1 --methods retro_sensitivity --eta 1,2 -o " + no_oracle).status, 0);
  const ToolRun r2 = run_tool("plot " + no_oracle + " -o " + prefix2);
  EXPECT_EQ(r2.status, 0) << r2.out;
  EXPECT_TRUE(is_png(prefix2 + "-vs-eta.png"));
}

// A sweep over the horizon T gives the regret-vs-T figure; its summary lists, per method and T, the
// medians of the table's regret and control-cost difference (one throw: the row's values) and the count.
TEST(PlotCommand, RegretVsHorizonFigureFromAHorizonSweep) {
  const std::string csv = tmp_path("plot_hz.csv"), prefix = tmp_path("plot_hz");
  std::remove((prefix + "-regret-vs-horizon.png").c_str());
  ASSERT_EQ(run_tool("sweep --throws 1 --seed 3 --methods oracle,warm_start_mpc --horizon 25,50 -o " + csv).status, 0);
  const ToolRun r = run_tool("plot " + csv + " -o " + prefix);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(is_png(prefix + "-regret-vs-horizon.png")) << r.out;
  const auto lines = table_lines(csv);
  const auto header = split(lines[0]);
  auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  ASSERT_EQ(lines.size(), 5u);
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto f = split(lines[i]);
    char regret[64], ccd[64];
    std::snprintf(regret, sizeof regret, "%.9g", std::stod(f[col("regret")]));
    std::snprintf(ccd, sizeof ccd, "%.9g", std::stod(f[col("control_cost_difference")]));
    const std::string expect = f[col("method")] + " T=" + f[col("horizon_steps")] + ": median regret " + regret +
                               ", median control-cost difference " + ccd + ", caught " + f[col("caught")] + " of 1";
    EXPECT_NE(r.out.find(expect), std::string::npos) << expect << "\n" << r.out;
  }
  // one T: no such figure
  const std::string one = tmp_path("plot_hz_one.csv"), prefix1 = tmp_path("plot_hz_one");
  std::remove((prefix1 + "-regret-vs-horizon.png").c_str());
  ASSERT_EQ(run_tool("sweep --throws 1 --methods oracle,warm_start_mpc -o " + one).status, 0);
  ASSERT_EQ(run_tool("plot " + one + " -o " + prefix1).status, 0);
  EXPECT_FALSE(exists(prefix1 + "-regret-vs-horizon.png"));
}

TEST(PlotCommand, MalformedInputNamesFileLineAndField) {
  const std::string csv = tmp_path("plot_good.csv"), bad = tmp_path("plot_bad.csv"), png = tmp_path("plot_bad.png");
  ASSERT_EQ(run_tool("sim --trace " + csv).status, 0);
  const auto lines = lines_of(read_file(csv));
  auto expect_error = [&](const std::string& text, const std::string& message) {
    write_file(bad, text);
    std::remove(png.c_str());
    const ToolRun r = run_tool("plot " + bad + " -o " + png);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find(message), std::string::npos) << "expected: " << message << "\ngot: " << r.out;
    EXPECT_FALSE(exists(png));
    EXPECT_FALSE(exists(png + ".tmp"));
  };
  // replace field `col` (0-based) of file line `line` (1-based)
  auto edit = [&](std::size_t line, std::size_t col, const std::string& value) {
    std::string out;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      if (i + 1 != line) {
        out += lines[i] + "\n";
        continue;
      }
      auto f = split(lines[i]);
      f[col] = value;
      for (std::size_t k = 0; k < f.size(); ++k) out += (k ? "," : "") + f[k];
      out += "\n";
    }
    return out;
  };
  std::size_t first_data = 0, scenario_seed_line = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (first_data == 0 && lines[i][0] != '#') first_data = i + 1;
    if (lines[i].rfind("#scenario| seed:", 0) == 0) scenario_seed_line = i + 1;
  }
  ASSERT_GT(first_data, 2u);
  ASSERT_GT(scenario_seed_line, 2u);
  const std::string at = bad + ":" + std::to_string(first_data + 3) + ": ";
  expect_error(edit(first_data + 3, 12, "abc"), at + "q_cmd3: expected a number, got 'abc'");
  expect_error(edit(first_data + 3, 1, "2.5"), at + "state: expected an integer in [0, 255], got '2.5'");
  expect_error(edit(first_data + 3, 24, "7"), at + "has_intercept: expected an integer in [0, 1], got '7'");
  expect_error(edit(1, 3, "joint1"), bad + ":1: header: expected column 'q1' (column 4), got 'joint1'");
  expect_error("t_s,state,tick_us\n", bad + ":1: header: missing column 'q1'");
  expect_error(lines[0] + "\n0.001,1,2\n", bad + ":2: row: expected 43 fields, got 3");
  expect_error("time,x\n1,2\n", bad + ":1: header: neither a trace");
  expect_error("", bad + ":1: header: empty file");
  // the meta lines: an unknown method, and a bad field of the embedded scenario at its line in the file
  std::string text;
  for (const auto& l : lines) text += (l == "# method: retro_sensitivity" ? "# method: nonsense" : l) + "\n";
  expect_error(text, bad + ":3: method: unknown method 'nonsense'");
  text.clear();
  for (std::size_t i = 0; i < lines.size(); ++i) text += (i + 1 == scenario_seed_line ? "#scenario| seed: abc" : lines[i]) + "\n";
  expect_error(text, bad + ":" + std::to_string(scenario_seed_line) + ":");
  expect_error(text, "seed");
  // a sweep table with a bad field
  const std::string table = tmp_path("plot_table.csv");
  ASSERT_EQ(run_tool("sweep --throws 1 --methods oracle -o " + table).status, 0);
  const auto t = table_lines(table);
  auto f = split(t[1]);
  const auto h = split(t[0]);
  f[static_cast<std::size_t>(std::find(h.begin(), h.end(), "caught") - h.begin())] = "yes";
  std::string row;
  for (std::size_t k = 0; k < f.size(); ++k) row += (k ? "," : "") + f[k];
  expect_error(t[0] + "\n" + row + "\n", bad + ":2: caught: expected an integer in [0, 1], got 'yes'");
}

}  // namespace
