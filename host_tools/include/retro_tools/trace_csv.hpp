#pragma once
// The per-tick trace of a catch: its row, its CSV format (written by `retro sim --trace`, read by
// `retro plot`, `retro replay` and the Python module) and the meta lines that make it replayable.
#include <iosfwd>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "retro/sim/scenario.hpp"
#include "retro_tools/catch_config.hpp"

namespace retro::tools {

struct TraceRow {
  double t_s = 0;
  int state = 0;
  double tick_us = 0;
  Eigen::Matrix<double, 7, 1> q = Eigen::Matrix<double, 7, 1>::Zero();      // measured (plant), rad
  Eigen::Matrix<double, 7, 1> q_cmd = Eigen::Matrix<double, 7, 1>::Zero();  // commanded, rad
  Eigen::Vector3d tcp = Eigen::Vector3d::Zero();        // m (plant truth)
  Eigen::Vector3d ball = Eigen::Vector3d::Zero();       // m (plant truth)
  int ball_phase = 0;
  bool has_intercept = false;
  Eigen::Vector3d intercept = Eigen::Vector3d::Zero();  // m, the controller's current intercept point
  double intercept_t_s = 0;
  double max_kl = 0;
  Eigen::Matrix<double, 7, 1> cmd = Eigen::Matrix<double, 7, 1>::Zero();    // sent: rad (position) or N m (torque)
  // The covariance of the intercept point under the belief the plan in force was made or adjusted for
  // (m^2, base frame; zero while there is no intercept). Traces without these columns read as zero.
  Eigen::Matrix3d intercept_cov = Eigen::Matrix3d::Zero();
  // The plan's predicted hand path: the TCP (m) at each knot of the plan in force, set on the rows where
  // that plan changed (a new plan, a re-plan or an adjustment) and empty elsewhere. Written as comment
  // lines "#plan| <t_s> x0 y0 z0 x1 ..." in the comment block before the rows (so every line after it is
  // a row), the columns unchanged; readers that skip '#' lines are unaffected.
  std::vector<Eigen::Vector3d> plan_tcp;
};

// The trace CSV's columns in order; with_command adds cmd1..cmd7 (the value sent), with_covariance (only
// with with_command) the intercept covariance's upper triangle icov_xx, icov_xy, icov_xz, icov_yy,
// icov_yz, icov_zz. Older traces lack the later groups; the reader accepts each prefix.
[[nodiscard]] std::vector<std::string> trace_columns(bool with_command, bool with_covariance = false);
// The values of one row in the order of trace_columns(true, true) (integers as doubles), for writers of
// other formats (the Python module's arrays, the 3D viewer) that must agree with the CSV.
[[nodiscard]] std::vector<double> trace_row_values(const TraceRow& row);

// CSV of the trace (header + rows), written atomically (retro_tools/atomic_file.hpp). Empty on success, else
// the error.
[[nodiscard]] std::string write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows);
// ---- Replayable traces (retro replay, retro plot) ---------------------------------------------------------
// A trace may carry what is needed to re-run it: comment lines right after the CSV header line,
//
//   # retro-trace-meta/1
//   # method: retro_sensitivity
//   #scenario| <one line of the run's scenario YAML: name, seed, duration, ball, camera, integrator, the throw>
//   #config| <one line of the --config YAML the run used (none: the built-in defaults)>
//
// The columns are the same with or without them, so readers that skip '#' lines (gnuplot, pandas
// comment='#') read both; read_trace_csv reads both (meta.present tells which).
struct TraceMeta {
  bool present = false;     // read_trace_csv: the trace carried the meta lines
  std::string method;       // control::to_string(method)
  sim::Scenario scenario;   // exactly one throw; scenario.seed is the run seed, scenario.name the run's name
  std::string config_text;  // the YAML config text of the run (empty: the built-in defaults)
};

// The meta of run_catch(cfg, ball_throw, seed, method, name, ...) with `config_text` (the --config file's text).
[[nodiscard]] TraceMeta make_trace_meta(const CatchConfig& cfg, const sim::BallThrow& ball_throw, std::uint64_t seed,
                                        control::Method method, const std::string& name, const std::string& config_text);
// The meta comment lines (each ends with '\n'); write_trace_csv puts them right after the header line.
void write_trace_meta(std::ostream& out, const TraceMeta& meta);
// write_trace_csv with the meta lines (meta == nullptr: no meta lines).
[[nodiscard]] std::string write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows,
                                          const TraceMeta* meta);
// Reads a trace written by write_trace_csv (with or without meta, with or without the command and covariance
// columns; other extra columns are ignored).
// Empty on success, else "<path>:<line>: <field>: <problem>"; `rows` / `meta` are only assigned on success.
[[nodiscard]] std::string read_trace_csv(const std::string& path, std::vector<TraceRow>& rows, TraceMeta& meta);
// The configuration of a recorded run: the built-in defaults, then `config_text` (the recorded one unless the
// caller replaces it), then the recorded scenario's ball, camera, integrator and duration. Empty on success.
[[nodiscard]] std::string config_from_trace_meta(const TraceMeta& meta, const std::string& config_text,
                                                 const std::string& config_source, CatchConfig& out);
// The value a trace CSV stores for x (the writer's "%.9g"), so that a re-run compares exactly with a record.
[[nodiscard]] double trace_csv_value(double x);

}  // namespace retro::tools
