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

// Written to <path>.tmp, then renamed. Empty on success, else the error.
[[nodiscard]] std::string write_sweep_table(const std::string& path, const std::vector<SweepRow>& rows);
// Empty on success, else "<path>:<line>: <field>: <problem>"; `rows` is only assigned on success.
[[nodiscard]] std::string read_sweep_table(const std::string& path, std::vector<SweepRow>& rows);

// regret = cost - cost of the oracle row with the same throw and point (0 for the oracle itself), and
// control_cost_difference likewise; cleared where there is no such oracle row.
void fill_regret(std::vector<SweepRow>& rows);

// Reads every table, sorts the rows by job, rejects a job that appears twice (the message names both
// places), and fills the regret across the shards. Empty on success.
[[nodiscard]] std::string merge_sweep_tables(const std::vector<std::string>& paths, std::vector<SweepRow>& out);

}  // namespace retro::tools
