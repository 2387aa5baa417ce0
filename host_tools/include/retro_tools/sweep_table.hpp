#pragma once
// The table of `retro sweep` (one CSV row per throw x method x parameter point), read by `retro plot`
// and `retro sweep merge`. Columns (in this order, the header line names them):
//
//   job, point, throw, seed, method, kl_threshold, eta, noise_std_m,         which run (the sweep's job index)
//   horizon_steps,                                                           and its parameter point
//   scenario, caught, miss_distance_m, ..., controller_state, status,        the ThrowSummary (retro sim --json)
//   peak_tcp_speed_mps, ..., peak_external_torque_nm                         with the measured peaks
//
// Tables written before horizon_steps existed (the same columns without it) are still read: every run then
// had the compile-time T = 50 (kDefaultCatchHorizon), which is what their rows get. Tables written before
// the measured peaks (ending at status) are read with the peaks 0.
// `caught` is 1 or 0; `regret` and `control_cost_difference` are empty when the table has no oracle row
// for the same throw and parameter point. Numbers are written in round-trip form (%.17g), so reading and
// writing a table again gives the same bytes. Fields containing ',' or '"' are quoted ("" for a quote).
//
// Right after the header a table may carry one parameters line (written by `retro sweep`; readers that
// skip '#' lines, gnuplot and pandas with comment='#', read the table unchanged):
//
//   # retro-sweep/1 throws=20 seed=3 methods=oracle,retro_paper kl_threshold=0.5 ... config=... jobs=200 shard=0/2
//
// It says which sweep the rows belong to: `--resume` refuses a table of another sweep, and merge refuses
// to combine tables of different sweeps (the shard aside). Other '#' lines are skipped.
#include <cstdint>
#include <string>
#include <vector>

#include "retro_tools/catch_sim.hpp"

namespace retro::tools {

struct SweepRow {
  std::uint64_t job = 0;          // index in the sweep's job list (the order of the table)
  std::uint32_t point = 0;        // index of the parameter point
  std::uint32_t throw_index = 0;  // index of the throw (throw i of `retro sim --random N --seed S`)
  std::uint64_t seed = 0;         // run seed of the throw (sensor noise)
  double kl_threshold = 0;        // controller.kl_threshold (lambda), nats
  double eta = 0;                 // planner.retro_paper.eta (temperature, cost units)
  double noise_std_m = 0;         // camera.noise_std_m, m
  int horizon_steps = kDefaultCatchHorizon;  // planner.horizon_steps, the plan's T (knots)
  ThrowSummary summary;
  int source_line = 0;            // read_sweep_table: the line it came from (for messages); not written
};

[[nodiscard]] std::vector<std::string> sweep_columns();
// The columns of the tables written before horizon_steps (read as T = kDefaultCatchHorizon).
[[nodiscard]] std::vector<std::string> legacy_sweep_columns();

// The tag that starts the parameters line.
inline constexpr const char* kSweepParamsTag = "# retro-sweep/1";

// The header line and (params not empty) the parameters line.
[[nodiscard]] std::string sweep_table_head(const std::string& params);
// One row's line (ends with '\n').
[[nodiscard]] std::string sweep_table_row(const SweepRow& row);
// The whole table, written atomically (retro_tools/atomic_file.hpp). Empty on success, else the error.
[[nodiscard]] std::string write_sweep_table(const std::string& path, const std::vector<SweepRow>& rows,
                                            const std::string& params = "");
// Empty on success, else "<path>:<line>: <field>: <problem>"; `rows` (and *params: the parameters line
// without its tag, empty when there is none) are only assigned on success.
[[nodiscard]] std::string read_sweep_table(const std::string& path, std::vector<SweepRow>& rows,
                                           std::string* params = nullptr);

// Appends rows to an existing table as runs end: each row is one write() and is fdatasync'ed before
// append() returns, so the file is a valid table at every moment and a killed sweep keeps every row it
// reported. open() takes an exclusive flock on the table for as long as it is open, so that two sweeps
// never append to one table ("<path>: another retro sweep is writing this table"). Failure modes: open
// and append return "<path>: <what>: <strerror>".
class SweepTableAppender {
 public:
  SweepTableAppender() = default;
  ~SweepTableAppender() { close(); }
  SweepTableAppender(const SweepTableAppender&) = delete;
  SweepTableAppender& operator=(const SweepTableAppender&) = delete;
  [[nodiscard]] std::string open(const std::string& path);
  [[nodiscard]] std::string append(const SweepRow& row);
  void close();

 private:
  std::string path_;
  int fd_ = -1;
};

// True while a SweepTableAppender of another process (or this one) holds the table open.
[[nodiscard]] bool sweep_table_in_use(const std::string& path);

// A table whose last line has no '\n' (the machine stopped in the middle of a row) loses that line, so
// that it reads and can be appended to. `dropped` says whether it did. Empty on success.
[[nodiscard]] std::string drop_partial_last_line(const std::string& path, bool& dropped);

// The parameters without the shard= token (what the shards of one sweep have in common).
[[nodiscard]] std::string sweep_params_without_shard(const std::string& params);

// regret = cost - cost of the oracle row with the same throw and point (0 for the oracle itself), and
// control_cost_difference likewise; cleared where there is no such oracle row.
void fill_regret(std::vector<SweepRow>& rows);

// Reads every table, sorts the rows by job, rejects a job that appears twice (the message names both
// places) and tables of different sweeps (their parameters lines, the shard aside, differ; tables
// without one are not checked), and fills the regret across the shards. *params gets the common
// parameters (without the shard). Empty on success.
[[nodiscard]] std::string merge_sweep_tables(const std::vector<std::string>& paths, std::vector<SweepRow>& out,
                                             std::string* params = nullptr);

}  // namespace retro::tools
