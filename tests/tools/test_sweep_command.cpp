// End-to-end tests of `retro sweep`: the table has one row per throw x method x parameter point with the
// `retro sim --json` columns, and its rows equal `retro sim --random` runs of the same throws (the
// independent reference is the existing single-run command); the table does not depend on --jobs or
// on sharding + merge; bad arguments and malformed tables exit 1 naming the file, line and field, and
// leave no output behind.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <thread>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "tool_run.hpp"

namespace {

using namespace retro_tools_test;

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  [[nodiscard]] std::size_t col(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name;
    return static_cast<std::size_t>(it - header.begin());
  }
};

Table read_table(const std::string& path) {
  Table t;
  const auto lines = lines_of(read_file(path));
  if (lines.empty()) return t;
  t.header = split(lines[0]);
  for (std::size_t i = 1; i < lines.size(); ++i)
    if (!lines[i].empty() && lines[i][0] != '#') t.rows.push_back(split(lines[i]));  // the parameters line aside
  return t;
}

// The table without the measured compute-time columns (the only ones that depend on the machine).
std::string without_timing(const std::string& path) {
  const Table t = read_table(path);
  std::set<std::size_t> drop;
  for (const char* c : {"tick_us_median", "tick_us_max", "compute_ms_total"}) drop.insert(t.col(c));
  std::string out;
  auto add = [&](const std::vector<std::string>& f) {
    for (std::size_t i = 0; i < f.size(); ++i)
      if (!drop.count(i)) out += f[i] + ",";
    out += "\n";
  };
  add(t.header);
  for (const auto& l : lines_of(read_file(path)))
    if (!l.empty() && l[0] == '#') out += l + "\n";  // the parameters line
  for (const auto& r : t.rows) add(r);
  return out;
}

TEST(SweepCommand, HelpNamesTheOptionsAndTheSupportedHorizons) {
  const ToolRun r = run_tool("sweep --help");
  EXPECT_EQ(r.status, 0) << r.out;
  for (const char* s : {"--throws", "--methods", "--kl-threshold", "--eta", "--noise-std", "--horizon", "--jobs",
                        "--shard", "--progress", "--resume", "merge", "25, 50, 100"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  const ToolRun m = run_tool("sweep merge --help");
  EXPECT_EQ(m.status, 0) << m.out;
}

TEST(SweepCommand, RowsEqualRetroSimRunsOfTheSameThrows) {
  const std::string csv = tmp_path("sweep_rows.csv"), cfg = tmp_path("sweep_kl2.yaml");
  std::remove(csv.c_str());
  write_file(cfg, "controller:\n  kl_threshold: 2\n");
  const ToolRun r = run_tool("sweep --throws 2 --seed 7 --methods oracle,retro_sensitivity --kl-threshold 0.25,2 -o " + csv);
  ASSERT_EQ(r.status, 0) << r.out;
  const Table t = read_table(csv);
  ASSERT_EQ(t.rows.size(), 8u) << r.out;  // 2 throws x 2 methods x 2 points
  for (const auto& row : t.rows) ASSERT_EQ(row.size(), t.header.size());

  // every key of the `retro sim --json` summary is a column
  const ToolRun sim_o = run_tool("sim --random 2 --seed 7 --method oracle --json --config " + cfg, true);
  const ToolRun sim_r = run_tool("sim --random 2 --seed 7 --method retro_sensitivity --regret --json --config " + cfg, true);
  ASSERT_EQ(sim_o.status, 0) << sim_o.out;
  ASSERT_EQ(sim_r.status, 0) << sim_r.out;
  const auto jo = lines_of(sim_o.out), jr = lines_of(sim_r.out);
  ASSERT_EQ(jo.size(), 2u);
  ASSERT_EQ(jr.size(), 2u);
  const auto keys = nlohmann::json::parse(jo[0]);
  for (const auto& [key, value] : keys.items())
    EXPECT_NE(std::find(t.header.begin(), t.header.end(), key), t.header.end()) << key;

  // point 1 (kl_threshold 2) equals `retro sim --random 2 --seed 7` with kl_threshold 2
  const std::size_t c_point = t.col("point"), c_throw = t.col("throw"), c_method = t.col("method"),
                    c_kl = t.col("kl_threshold"), c_seed = t.col("seed");
  int compared = 0;
  for (const auto& row : t.rows) {
    EXPECT_EQ(row[c_kl], row[c_point] == "0" ? "0.25" : "2");
    EXPECT_EQ(std::stoull(row[c_seed]), 7u + std::stoull(row[c_throw]));
    if (row[c_point] != "1") continue;
    const std::size_t i = std::stoul(row[c_throw]);
    const auto j = nlohmann::json::parse(row[c_method] == "oracle" ? jo[i] : jr[i]);
    EXPECT_EQ(row[c_method], j["method"].get<std::string>());
    EXPECT_EQ(row[t.col("scenario")], j["scenario"].get<std::string>());
    EXPECT_EQ(row[t.col("caught")], j["caught"].get<bool>() ? "1" : "0");
    for (const char* k : {"miss_distance_m", "intercept_time_s", "cost", "control_cost", "relative_speed_mps", "regret",
                          "control_cost_difference", "peak_tcp_speed_mps", "peak_elbow_speed_mps",
                          "peak_joint_velocity_fraction", "peak_joint_torque_fraction", "peak_tracking_error_rad",
                          "peak_external_torque_nm"})
      EXPECT_EQ(std::stod(row[t.col(k)]), j[k].get<double>()) << k << " throw " << i << " " << row[c_method];
    for (const char* k : {"adjustments", "replans"})
      EXPECT_EQ(std::stoul(row[t.col(k)]), j[k].get<unsigned>()) << k;
    EXPECT_EQ(row[t.col("status")], j["status"].get<std::string>());
    ++compared;
  }
  EXPECT_EQ(compared, 4);
}

// The horizon T is a grid point like the others: rows carry it, the regret is against the oracle at the
// same T, a row equals `retro sim` with planner.horizon_steps in the config, and --horizon 50 (the
// default T) gives the table of a sweep without --horizon.
TEST(SweepCommand, HorizonIsAGridPointWithItsOwnOracle) {
  const std::string csv = tmp_path("sweep_hz.csv"), def = tmp_path("sweep_hz_default.csv"),
                    at50 = tmp_path("sweep_hz_50.csv"), cfg = tmp_path("sweep_hz25.yaml");
  const ToolRun r = run_tool("sweep --throws 1 --seed 7 --methods oracle,retro_sensitivity --horizon 25,100 -o " + csv);
  ASSERT_EQ(r.status, 0) << r.out;
  const Table t = read_table(csv);
  ASSERT_EQ(t.rows.size(), 4u) << r.out;  // 1 throw x 2 methods x 2 points
  const std::size_t c_h = t.col("horizon_steps"), c_point = t.col("point"), c_method = t.col("method"),
                    c_cost = t.col("cost"), c_cc = t.col("control_cost"), c_regret = t.col("regret"),
                    c_ccd = t.col("control_cost_difference");
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> by;  // (T, method) -> row
  for (const auto& row : t.rows) {
    EXPECT_EQ(row[c_point], row[c_h] == "25" ? "0" : "1");
    by[{row[c_h], row[c_method]}] = row;
  }
  ASSERT_EQ(by.size(), 4u);
  auto at = [&](const std::string& h, const std::string& m) -> const std::vector<std::string>& {
    return by.at({h, m});
  };
  for (const char* h : {"25", "100"}) {
    const auto& o = at(h, "oracle");
    const auto& m = at(h, "retro_sensitivity");
    EXPECT_EQ(std::stod(o[c_regret]), 0.0);
    EXPECT_EQ(std::stod(m[c_regret]), std::stod(m[c_cost]) - std::stod(o[c_cost])) << "T " << h;
    EXPECT_EQ(std::stod(m[c_ccd]), std::stod(m[c_cc]) - std::stod(o[c_cc])) << "T " << h;
  }
  // T changes the runs (else the column would be decoration)
  EXPECT_NE(at("25", "oracle")[c_cost], at("100", "oracle")[c_cost]);
  // the T = 25 rows are `retro sim` runs with planner.horizon_steps: 25
  write_file(cfg, "planner:\n  horizon_steps: 25\n");
  const ToolRun sim = run_tool("sim --random 1 --seed 7 --method retro_sensitivity --regret --json --config " + cfg, true);
  ASSERT_EQ(sim.status, 0) << sim.out;
  const auto j = nlohmann::json::parse(lines_of(sim.out).at(0));
  EXPECT_EQ(std::stod(at("25", "retro_sensitivity")[c_cost]), j["cost"].get<double>());
  EXPECT_EQ(std::stod(at("25", "retro_sensitivity")[c_regret]), j["regret"].get<double>());
  // the default T is 50, and --horizon 50 changes nothing else
  const std::string common = "sweep --throws 1 --seed 7 --methods oracle,warm_start_mpc ";
  ASSERT_EQ(run_tool(common + "-o " + def).status, 0);
  ASSERT_EQ(run_tool(common + "--horizon 50 -o " + at50).status, 0);
  const Table d = read_table(def);
  ASSERT_EQ(d.rows.size(), 2u);
  for (const auto& row : d.rows) EXPECT_EQ(row[d.col("horizon_steps")], "50");
  EXPECT_EQ(without_timing(def), without_timing(at50));
}

TEST(SweepCommand, SameTableForAnyJobsAndForMergedShards) {
  const std::string a = tmp_path("sweep_j1.csv"), b = tmp_path("sweep_j2.csv"), s0 = tmp_path("sweep_s0.csv"),
                    s1 = tmp_path("sweep_s1.csv"), m = tmp_path("sweep_merged.csv");
  const std::string common = "sweep --throws 3 --seed 11 --methods oracle,warm_start_mpc,retro_paper --noise-std 0.001,0.004 ";
  ASSERT_EQ(run_tool(common + "--jobs 1 -o " + a).status, 0);
  const ToolRun r2 = run_tool(common + "--jobs 2 -o " + b);
  ASSERT_EQ(r2.status, 0) << r2.out;
  EXPECT_EQ(r2.out.find(" runs ("), std::string::npos) << "progress without a TTY or --progress:\n" << r2.out;
  ASSERT_EQ(run_tool(common + "--shard 0/2 -o " + s0).status, 0);
  const ToolRun r1 = run_tool(common + "--jobs 2 --shard 1/2 --progress -o " + s1);
  ASSERT_EQ(r1.status, 0) << r1.out;
  EXPECT_NE(r1.out.find("retro sweep: 9/9 runs"), std::string::npos) << r1.out;  // --progress without a TTY
  const ToolRun mr = run_tool("sweep merge " + s1 + " " + s0 + " -o " + m);
  ASSERT_EQ(mr.status, 0) << mr.out;
  EXPECT_EQ(mr.out.find("of the sweep's"), std::string::npos) << mr.out;
  // one shard alone: merged, with a word that the sweep's other jobs are missing
  const ToolRun half = run_tool("sweep merge " + s0 + " -o " + tmp_path("sweep_half.csv"));
  ASSERT_EQ(half.status, 0) << half.out;
  EXPECT_NE(half.out.find("holds 9 of the sweep's 18 jobs"), std::string::npos) << half.out;
  EXPECT_EQ(read_table(a).rows.size(), 18u);
  EXPECT_EQ(read_table(s0).rows.size(), 9u);
  EXPECT_EQ(without_timing(a), without_timing(b));
  EXPECT_EQ(without_timing(a), without_timing(m));
  // the shards are disjoint: every N-th job
  const Table t0 = read_table(s0);
  for (const auto& row : t0.rows) EXPECT_EQ(std::stoul(row[t0.col("job")]) % 2, 0u);
}

TEST(SweepCommand, BadArgumentsAndMalformedTablesNameFileLineAndField) {
  const std::string good = tmp_path("sweep_good.csv"), bad = tmp_path("sweep_bad.csv"), out = tmp_path("sweep_out.csv");
  ASSERT_EQ(run_tool("sweep --throws 1 --methods oracle,retro_sensitivity -o " + good).status, 0);
  const auto lines = table_lines(good);  // header and rows (the parameters line aside)
  ASSERT_EQ(lines.size(), 3u);
  const Table t = read_table(good);

  auto expect_merge_error = [&](const std::string& text, const std::string& message) {
    write_file(bad, text);
    std::remove(out.c_str());
    const ToolRun r = run_tool("sweep merge " + bad + " -o " + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find(message), std::string::npos) << "expected: " << message << "\ngot: " << r.out;
    EXPECT_FALSE(exists(out)) << "half-written output";
    EXPECT_FALSE(exists(out + ".tmp"));
  };
  auto with_field = [&](std::size_t row, const std::string& column, const std::string& value) {
    auto f = t.rows[row];
    f[t.col(column)] = value;
    std::string line;
    for (std::size_t i = 0; i < f.size(); ++i) line += (i ? "," : "") + f[i];
    return lines[0] + "\n" + (row == 0 ? line + "\n" + lines[2] : lines[1] + "\n" + line) + "\n";
  };
  expect_merge_error(with_field(1, "miss_distance_m", "abc"), bad + ":3: miss_distance_m: expected a number, got 'abc'");
  expect_merge_error(with_field(0, "caught", "2"), bad + ":2: caught: expected an integer in [0, 1], got '2'");
  expect_merge_error(with_field(0, "method", "nonsense"), bad + ":2: method: unknown method 'nonsense'");
  expect_merge_error(with_field(1, "job", "-1"), bad + ":3: job: expected an integer");
  expect_merge_error(with_field(0, "horizon_steps", "0"), bad + ":2: horizon_steps: expected at least 1 knot, got 0");
  expect_merge_error(lines[0] + "\n" + lines[1] + "\n1,0,0\n", bad + ":3: row: expected 31 fields, got 3");
  std::string header = lines[0];
  header.replace(header.find("caught"), 6, "catched");
  expect_merge_error(header + "\n" + lines[1] + "\n", bad + ":1: header: expected column 'caught' (column 11), got 'catched'");
  expect_merge_error("", bad + ":1: header: empty file");
  // a table from before horizon_steps (the same columns without it) is read, its rows at T = 50
  {
    const std::size_t c_h = t.col("horizon_steps");
    std::string old;
    for (const auto& f : std::vector<std::vector<std::string>>{t.header, t.rows[0], t.rows[1]}) {
      for (std::size_t i = 0; i < f.size(); ++i)
        if (i != c_h) old += (old.empty() || old.back() == '\n' ? "" : ",") + f[i];
      old += "\n";
    }
    write_file(bad, old);
    std::remove(out.c_str());
    const ToolRun rm = run_tool("sweep merge " + bad + " -o " + out);
    ASSERT_EQ(rm.status, 0) << rm.out;
    EXPECT_EQ(read_table(out).rows, read_table(good).rows);
  }
  // tables of two different sweeps
  {
    const std::string other = tmp_path("sweep_other.csv");
    ASSERT_EQ(run_tool("sweep --throws 1 --seed 99 --methods warm_start_mpc -o " + other).status, 0);
    std::remove(out.c_str());
    const ToolRun ro = run_tool("sweep merge " + good + " " + other + " -o " + out);
    EXPECT_EQ(ro.status, 1) << ro.out;
    EXPECT_NE(ro.out.find(other + ": params: another sweep than " + good), std::string::npos) << ro.out;
    EXPECT_FALSE(exists(out));
  }
  // overlapping shards
  write_file(bad, read_file(good));
  ToolRun r = run_tool("sweep merge " + good + " " + bad + " -o " + out);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find(bad + ":3: job: job 0 appears twice (also in " + good + ")"), std::string::npos) << r.out;

  // bad arguments: exit 1, the option and field named, an existing output untouched
  const std::string bad_cfg = tmp_path("sweep_bad_horizon.yaml");
  write_file(bad_cfg, "planner:\n  horizon_steps: 64\n");
  write_file(out, "keep");
  struct Case {
    std::string args, message;
  };
  for (const Case& c : {Case{"--kl-threshold 0.5,-1", "controller.kl_threshold"}, Case{"--eta 0", "planner.retro_paper.eta"},
                        Case{"--noise-std 2", "camera.noise_std_m"}, Case{"--shard 2/2", "--shard"},
                        Case{"--shard x", "--shard"}, Case{"--methods oracle,nonsense", "--methods: unknown method 'nonsense'"},
                        Case{"--horizon 50,30", "planner.horizon_steps: unsupported value 30 (the planner is built for T = 25, 50, 100)"},
                        Case{"--horizon 0", "planner.horizon_steps: value 0 outside [1, 100000]"},
                        Case{"--config " + bad_cfg, bad_cfg + ":2:18: planner.horizon_steps: unsupported value 64"}}) {
    r = run_tool("sweep --throws 1 " + c.args + " -o " + out);
    EXPECT_EQ(r.status, 1) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << "\n" << r.out;
    EXPECT_EQ(read_file(out), "keep") << c.args;
  }
  r = run_tool("sweep --throws 1 --methods oracle -o " + tmp_path("no/such/dir/t.csv"));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no/such/dir/t.csv: cannot write"), std::string::npos) << r.out;
}

// Every long command shows the sweep's progress line with --progress when stderr is not a terminal (and
// nothing without it): done/total, the rate and the final count.
TEST(Progress, EveryLongCommandPrintsTheSameLineWithProgress) {
  const std::string gmm = tmp_path("progress.gmm"), tuned = tmp_path("progress.yaml");
  struct Case {
    std::string args, line;
  };
  for (const Case& c : {Case{"sim --random 2 --seed 3 --json", "retro sim: 2/2 throws (100%)"},
                        Case{"timing --throws 1 --replay-top 0 --json", "retro timing: 1/1 throws (100%)"},
                        Case{"fit-gmm --throws 60 --iterations 5 --validate-throws 10 --out " + gmm,
                             "retro fit-gmm: library: 60/60 throws (100%)"},
                        Case{"tune --throws 1 --evaluations 2 --regret-weight 0 -o " + tuned,
                             "retro tune: 2/2 evaluations (100%)"}}) {
    const ToolRun with = run_tool(c.args + " --progress");
    EXPECT_EQ(with.status, 0) << c.args << "\n" << with.out;
    EXPECT_NE(with.out.find(c.line), std::string::npos) << c.args << "\n" << with.out;
    EXPECT_NE(with.out.find("/s"), std::string::npos) << "the rate: " << with.out;
    const ToolRun without = run_tool(c.args, false);
    EXPECT_EQ(without.out.find(c.line), std::string::npos) << "progress without a terminal or --progress:\n"
                                                            << without.out;
  }
}

// Nothing is lost: a sweep killed (SIGKILL, or SIGINT: a clean stop) part way keeps every finished row on
// disk, and `--resume` runs only the missing jobs and gives the table of one uninterrupted run (the
// compute-time columns aside); a torn last row is dropped; a table of another sweep is refused, and so
// is a second sweep on a table being written.
class SweepResume : public ::testing::Test {
 protected:
  // 16 runs: enough that the sweep is still running when the second row is on disk
  const std::string common_ = "sweep --throws 8 --seed 13 --methods oracle,retro_paper ";
  std::vector<std::string> args(const std::string& out) const {
    return {"sweep", "--throws", "8", "--seed", "13", "--methods", "oracle,retro_paper", "-o", out};
  }
  // Starts the sweep, waits (bounded) until `rows` rows are on disk, runs `meanwhile`, sends `sig`; the
  // wait status.
  int interrupt(const std::string& out, std::size_t rows, int sig, const std::function<void()>& meanwhile = {}) {
    std::remove(out.c_str());
    const pid_t pid = spawn_tool(args(out), out + ".log");
    EXPECT_GT(pid, 0);
    for (int i = 0; i < 6000 && (!exists(out) || read_table(out).rows.size() < rows); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (meanwhile) meanwhile();
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return status;
  }
};

TEST_F(SweepResume, KilledAndInterruptedSweepsResumeToTheUninterruptedTable) {
  const std::string ref = tmp_path("resume_ref.csv"), killed = tmp_path("resume_killed.csv"),
                    stopped = tmp_path("resume_stopped.csv");
  const ToolRun r = run_tool(common_ + "-o " + ref);
  ASSERT_EQ(r.status, 0) << r.out;
  ASSERT_EQ(read_table(ref).rows.size(), 16u);

  // SIGKILL after 2 rows: those rows (at least) are on disk, in a valid table; while it runs, a second
  // sweep on the same table is refused (the table is locked) and changes nothing
  const int ks = interrupt(killed, 2, SIGKILL, [&] {
    const ToolRun second = run_tool(common_ + "--resume -o " + killed);
    EXPECT_EQ(second.status, 1) << second.out;
    EXPECT_NE(second.out.find(killed + ": another retro sweep is writing this table"), std::string::npos)
        << second.out;
  });
  ASSERT_TRUE(WIFSIGNALED(ks)) << "the sweep ended before it was killed";
  const std::size_t kept = read_table(killed).rows.size();
  EXPECT_GE(kept, 2u);
  EXPECT_LT(kept, 16u);
  // a row torn by the machine stopping mid-write is dropped on resume
  {
    std::ofstream f(killed, std::ios::app);
    f << "5,0,2,15,retro_pa";
  }
  const ToolRun rk = run_tool(common_ + "--resume -o " + killed);
  ASSERT_EQ(rk.status, 0) << rk.out;
  EXPECT_NE(rk.out.find("dropped a partial last row"), std::string::npos) << rk.out;
  EXPECT_NE(rk.out.find(std::to_string(kept) + " of them from the resumed table"), std::string::npos) << rk.out;
  EXPECT_EQ(without_timing(killed), without_timing(ref));

  // SIGINT after 1 row: a clean stop (exit 130) that keeps the finished rows and says how to go on
  const int ss = interrupt(stopped, 1, SIGINT);
  ASSERT_TRUE(WIFEXITED(ss)) << "SIGINT should stop the sweep cleanly";
  EXPECT_EQ(WEXITSTATUS(ss), 130);
  const std::string log = read_file(stopped + ".log");
  EXPECT_NE(log.find("interrupted: " + stopped + " holds"), std::string::npos) << log;
  EXPECT_NE(log.find("--resume"), std::string::npos) << log;
  const std::size_t kept_int = read_table(stopped).rows.size();
  EXPECT_GE(kept_int, 1u);
  EXPECT_LT(kept_int, 16u);
  // resuming a table with other parameters is refused, and the table is left as it was
  const std::string before = read_file(stopped);
  const ToolRun other = run_tool("sweep --throws 8 --seed 14 --methods oracle,retro_paper --resume -o " + stopped);
  EXPECT_EQ(other.status, 1) << other.out;
  EXPECT_NE(other.out.find(stopped + ": --resume: the table is of another sweep"), std::string::npos) << other.out;
  EXPECT_EQ(read_file(stopped), before);
  const ToolRun rs = run_tool(common_ + "--resume -o " + stopped);
  ASSERT_EQ(rs.status, 0) << rs.out;
  EXPECT_EQ(without_timing(stopped), without_timing(ref));
  // resuming a complete table runs nothing and keeps it
  const ToolRun again = run_tool(common_ + "--resume -o " + stopped);
  ASSERT_EQ(again.status, 0) << again.out;
  EXPECT_NE(again.out.find("16 of them from the resumed table"), std::string::npos) << again.out;
  EXPECT_EQ(without_timing(stopped), without_timing(ref));
}

}  // namespace
