// End-to-end tests of `retro replay`: a trace recorded by `retro sim --trace` (random throw, non-default
// method and config) replays identically (exit 0); edits of the record at known ticks are reported at
// exactly those ticks with exactly the edited size (exit 3); malformed traces exit 1 naming the file,
// line and field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "tool_run.hpp"

namespace {

using namespace retro_tools_test;

// Records one trace: a random throw, retro_paper, a config file that is not the defaults. The paper form
// drives the hand past the Panda's speed limit on this throw; its TCP-speed reflex is off, so that the
// trace runs past the catch.
std::string record(const std::string& name) {
  const std::string csv = tmp_path(name + ".csv"), cfg = tmp_path(name + ".yaml");
  write_file(cfg, "controller:\n  kl_threshold: 1.5\n  reflexes:\n    tcp_speed_mps: 0\ncamera:\n  noise_std_m: 0.003\n");
  const ToolRun r = run_tool("sim --random 1 --seed 5 --method retro_paper --config " + cfg + " --trace " + csv);
  EXPECT_EQ(r.status, 0) << r.out;
  return csv;
}

struct Trace {
  std::vector<std::string> lines;
  std::size_t first_data = 0;  // index of the first data line
};

Trace load(const std::string& path) {
  Trace t;
  t.lines = lines_of(read_file(path));
  for (std::size_t i = 1; i < t.lines.size(); ++i)
    if (t.lines[i][0] != '#') {
      t.first_data = i;
      break;
    }
  return t;
}

std::string join(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

std::string text_of(const Trace& t) {
  std::string s;
  for (const auto& l : t.lines) s += l + "\n";
  return s;
}

nlohmann::json replay_json(const std::string& path, int& status) {
  const ToolRun r = run_tool("replay --json " + path, true);
  status = r.status;
  return nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
}

TEST(ReplayCommand, ASimTraceReplaysIdentically) {
  const std::string csv = record("replay_same");
  const ToolRun r = run_tool("replay " + csv);
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("identical"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("random#0, retro_paper, seed 5"), std::string::npos) << r.out;
  int status = -1;
  const auto j = replay_json(csv, status);
  EXPECT_EQ(status, 0);
  EXPECT_TRUE(j["identical"].get<bool>());
  const Trace t = load(csv);
  EXPECT_EQ(j["recorded_ticks"].get<std::size_t>(), t.lines.size() - t.first_data);
  EXPECT_EQ(j["replayed_ticks"].get<std::size_t>(), t.lines.size() - t.first_data);
  EXPECT_EQ(j["max_q_cmd_difference_rad"].get<double>(), 0.0);
  // the replayed trace written back is the same decisions (states and commands) as the record
  const std::string again = tmp_path("replay_again.csv");
  ASSERT_EQ(run_tool("replay " + csv + " --trace-out " + again).status, 0);
  const Trace u = load(again);
  ASSERT_EQ(u.lines.size(), t.lines.size());
  for (std::size_t i = t.first_data; i < t.lines.size(); ++i) {
    auto a = split(t.lines[i]), b = split(u.lines[i]);
    a[2] = b[2] = "";  // tick_us: the measured compute time
    ASSERT_EQ(join(a), join(b)) << "line " << i + 1;
  }
  // another config changes the decisions
  const std::string cfg = tmp_path("replay_other.yaml");
  write_file(cfg, "controller:\n  kl_threshold: 0.01\n");
  const ToolRun d = run_tool("replay " + csv + " --config " + cfg);
  EXPECT_EQ(d.status, 3) << d.out;
  EXPECT_NE(d.out.find("DIFFERENT"), std::string::npos) << d.out;
}

TEST(ReplayCommand, ReportsEditedCommandsAndTransitionsAtTheirTicks) {
  const std::string csv = record("replay_edit"), edited = tmp_path("replay_edited.csv");
  Trace t = load(csv);
  ASSERT_GT(t.lines.size(), t.first_data + 600);
  // q_cmd4 (column 14) of tick 500 moved by 0.25 rad
  {
    Trace e = t;
    auto f = split(e.lines[t.first_data + 500]);
    f[13] = std::to_string(std::stod(f[13]) + 0.25);
    e.lines[t.first_data + 500] = join(f);
    write_file(edited, text_of(e));
    int status = -1;
    const auto j = replay_json(edited, status);
    EXPECT_EQ(status, 3);
    EXPECT_FALSE(j["identical"].get<bool>());
    EXPECT_EQ(j["max_q_cmd_difference_tick"].get<std::size_t>(), 500u);
    EXPECT_EQ(j["max_q_cmd_difference_joint"].get<int>(), 4);
    EXPECT_NEAR(j["max_q_cmd_difference_rad"].get<double>(), 0.25, 1e-6);
    EXPECT_EQ(j["first_q_cmd_difference_tick"].get<std::size_t>(), 500u);
    EXPECT_TRUE(j["first_state_difference_tick"].is_null());
    EXPECT_TRUE(j["differing_transitions"].empty());
    // within a tolerance above the edit it counts as identical
    const ToolRun r = run_tool("replay --tolerance 0.3 " + edited);
    EXPECT_EQ(r.status, 0) << r.out;
  }
  // the first state transition after tick 0 delayed by one tick in the record
  {
    std::size_t k = 0;
    for (std::size_t i = t.first_data + 1; i < t.lines.size(); ++i)
      if (split(t.lines[i])[1] != split(t.lines[i - 1])[1]) {
        k = i;
        break;
      }
    ASSERT_GT(k, 0u);
    const std::size_t tick = k - t.first_data;
    Trace e = t;
    auto f = split(e.lines[k]);
    f[1] = split(t.lines[k - 1])[1];
    e.lines[k] = join(f);
    write_file(edited, text_of(e));
    int status = -1;
    const auto j = replay_json(edited, status);
    EXPECT_EQ(status, 3);
    EXPECT_EQ(j["first_state_difference_tick"].get<std::size_t>(), tick);
    ASSERT_FALSE(j["differing_transitions"].empty());
    const auto& d = j["differing_transitions"][0];
    EXPECT_EQ(d["recorded"]["tick"].get<std::size_t>(), tick + 1);
    EXPECT_EQ(d["replayed"]["tick"].get<std::size_t>(), tick);
    EXPECT_EQ(d["recorded"]["to"], d["replayed"]["to"]);
  }
}

TEST(ReplayCommand, MalformedTracesNameFileLineAndField) {
  const std::string csv = record("replay_bad_src"), bad = tmp_path("replay_bad.csv");
  const Trace t = load(csv);
  auto expect_error = [&](const std::string& text, const std::string& message) {
    write_file(bad, text);
    const ToolRun r = run_tool("replay " + bad);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find(message), std::string::npos) << "expected: " << message << "\ngot: " << r.out;
  };
  // a trace without the meta lines cannot be replayed
  std::string old;
  for (const auto& l : t.lines)
    if (l[0] != '#') old += l + "\n";
  expect_error(old, bad + ":2: meta: no '# retro-trace-meta/1' lines");
  // a bad number and a short row, at their lines
  Trace e = t;
  auto f = split(e.lines[t.first_data + 10]);
  f[0] = "0.01x";
  e.lines[t.first_data + 10] = join(f);
  expect_error(text_of(e), bad + ":" + std::to_string(t.first_data + 11) + ": t_s: expected a number, got '0.01x'");
  e = t;
  e.lines[t.first_data + 5] = "0.005,1";
  expect_error(text_of(e), bad + ":" + std::to_string(t.first_data + 6) + ": row: expected 43 fields, got 2");
  // an unknown meta line, a scenario with two throws
  e = t;
  e.lines.insert(e.lines.begin() + 3, "# seed: 5");
  expect_error(text_of(e), bad + ":4: meta: unknown meta line '# seed: 5'");
  e = t;
  std::vector<std::string> extra;
  for (std::size_t i = 0; i < e.lines.size(); ++i)
    if (e.lines[i].rfind("#scenario|   - release_time_s", 0) == 0)
      for (std::size_t k = i; k < e.lines.size() && e.lines[k].rfind("#scenario|   ", 0) == 0; ++k) extra.push_back(e.lines[k]);
  ASSERT_FALSE(extra.empty());
  std::size_t after = 0;
  for (std::size_t i = 0; i < e.lines.size(); ++i)
    if (e.lines[i].rfind("#scenario|", 0) == 0) after = i;
  e.lines.insert(e.lines.begin() + static_cast<std::ptrdiff_t>(after + 1), extra.begin(), extra.end());
  expect_error(text_of(e), "scenario.throws: expected exactly one throw, got 2");
  // the recorded config text is checked like a config file
  e = t;
  for (auto& l : e.lines)
    if (l == "#config|   kl_threshold: 1.5") l = "#config|   kl_threshold: -1.5";
  expect_error(text_of(e), "(recorded config):2:");
  expect_error(text_of(e), "controller.kl_threshold");
}

}  // namespace
