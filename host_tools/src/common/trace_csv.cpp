// The trace CSV: its columns, writer, reader and the meta comment lines (see retro_tools/trace_csv.hpp).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "retro_tools/trace_csv.hpp"

#include "retro_tools/atomic_file.hpp"

namespace retro::tools {

std::vector<std::string> trace_columns(bool with_command, bool with_covariance) {
  std::vector<std::string> c = {"t_s", "state", "tick_us"};
  for (int i = 1; i <= 7; ++i) c.push_back("q" + std::to_string(i));
  for (int i = 1; i <= 7; ++i) c.push_back("q_cmd" + std::to_string(i));
  for (const char* n : {"tcp_x", "tcp_y", "tcp_z", "ball_x", "ball_y", "ball_z", "ball_phase", "has_intercept",
                        "intercept_x", "intercept_y", "intercept_z", "intercept_t_s", "max_kl"})
    c.emplace_back(n);
  if (with_command)
    for (int i = 1; i <= 7; ++i) c.push_back("cmd" + std::to_string(i));
  if (with_command && with_covariance)
    for (const char* n : {"icov_xx", "icov_xy", "icov_xz", "icov_yy", "icov_yz", "icov_zz"}) c.emplace_back(n);
  return c;
}

namespace {
// The upper triangle of a symmetric 3x3 in the order of the icov_* columns.
constexpr int kCovRow[6] = {0, 0, 0, 1, 1, 2};
constexpr int kCovCol[6] = {0, 1, 2, 1, 2, 2};
}  // namespace

std::vector<double> trace_row_values(const TraceRow& r) {
  std::vector<double> v;
  v.reserve(trace_columns(true, true).size());
  v.push_back(r.t_s);
  v.push_back(r.state);
  v.push_back(r.tick_us);
  for (int i = 0; i < 7; ++i) v.push_back(r.q(i));
  for (int i = 0; i < 7; ++i) v.push_back(r.q_cmd(i));
  for (int i = 0; i < 3; ++i) v.push_back(r.tcp(i));
  for (int i = 0; i < 3; ++i) v.push_back(r.ball(i));
  v.push_back(r.ball_phase);
  v.push_back(r.has_intercept ? 1.0 : 0.0);
  for (int i = 0; i < 3; ++i) v.push_back(r.intercept(i));
  v.push_back(r.intercept_t_s);
  v.push_back(r.max_kl);
  for (int i = 0; i < 7; ++i) v.push_back(r.cmd(i));
  for (int i = 0; i < 6; ++i) v.push_back(r.intercept_cov(kCovRow[i], kCovCol[i]));
  return v;
}

namespace {

constexpr const char* kMetaTag = "# retro-trace-meta/1";
constexpr const char* kMethodKey = "# method: ";
constexpr const char* kScenarioPrefix = "#scenario| ";
constexpr const char* kConfigPrefix = "#config| ";
constexpr const char* kPlanPrefix = "#plan| ";


std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : line) {
    if (ch == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (ch != '\r') {
      cur += ch;
    }
  }
  out.push_back(cur);
  return out;
}

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

void write_prefixed(std::ostream& out, const char* prefix, const std::string& text) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out << prefix << line << '\n';
}

// "<source>:<L>:..." -> "<source>:<L + offset>:..." (messages of an embedded YAML text, mapped to file lines).
std::string shift_line(const std::string& message, const std::string& source, int offset) {
  const std::string head = source + ":";
  if (!starts_with(message, head.c_str())) return message;
  std::size_t i = head.size();
  int line = 0;
  bool digits = false;
  while (i < message.size() && message[i] >= '0' && message[i] <= '9') {
    line = line * 10 + (message[i] - '0');
    ++i;
    digits = true;
  }
  if (!digits) return message;
  return head + std::to_string(line + offset) + message.substr(i);
}

}  // namespace

double trace_csv_value(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return std::strtod(buf, nullptr);
}

TraceMeta make_trace_meta(const CatchConfig& cfg, const sim::BallThrow& ball_throw, std::uint64_t seed,
                          control::Method method, const std::string& name, const std::string& config_text) {
  TraceMeta m;
  m.present = true;
  m.method = control::to_string(method);
  m.config_text = config_text;
  sim::Scenario& s = m.scenario;
  s.name = name;
  s.seed = seed;
  s.duration_s = cfg.duration_s;
  s.initial_q = cfg.controller.q_home;
  s.ball = cfg.sim.plant.ball;
  s.camera = cfg.sim.camera;
  s.integrator = cfg.sim.plant.integrator;
  s.throws = {ball_throw};
  return m;
}

void write_trace_meta(std::ostream& out, const TraceMeta& meta) {
  out << kMetaTag << '\n' << kMethodKey << meta.method << '\n';
  write_prefixed(out, kScenarioPrefix, sim::scenario_to_yaml(meta.scenario));
  write_prefixed(out, kConfigPrefix, meta.config_text);
}

std::string read_trace_csv(const std::string& path, std::vector<TraceRow>& rows_out, TraceMeta& meta_out) {
  std::ifstream f(path);
  if (!f) return path + ": cannot open the trace file";
  std::vector<std::string> columns = trace_columns(false);
  std::size_t n_columns = columns.size();
  auto at = [&](int line, const std::string& field) { return path + ":" + std::to_string(line) + ": " + field + ": "; };

  std::string line;
  int line_no = 0;
  if (!std::getline(f, line)) return at(1, "header") + "empty file (expected the trace header line)";
  line_no = 1;
  {
    const auto names = split_commas(line);
    for (std::size_t i = 0; i < n_columns; ++i) {
      if (i >= names.size())
        return at(1, "header") + "missing column '" + columns[i] + "' (column " + std::to_string(i + 1) +
               "): not a retro trace";
      if (names[i] != columns[i])
        return at(1, "header") + "expected column '" + columns[i] + "' (column " + std::to_string(i + 1) +
               "), got '" + names[i] + "'";
    }
    // the command columns (added after max_kl; older traces end at max_kl)
    const std::vector<std::string> with_cmd = trace_columns(true);
    if (names.size() >= with_cmd.size() && names[n_columns] == with_cmd[n_columns]) {
      columns = with_cmd;
      n_columns = columns.size();
      // the covariance columns (added after cmd7)
      const std::vector<std::string> with_cov = trace_columns(true, true);
      if (names.size() >= with_cov.size() && names[n_columns] == with_cov[n_columns]) {
        columns = with_cov;
        n_columns = columns.size();
      }
    }
  }

  struct PlanLine {
    double t_s;
    int line;
    std::vector<Eigen::Vector3d> path;
  };
  std::vector<PlanLine> plans;
  TraceMeta meta;
  std::string scenario_text;
  int scenario_first_line = 0;
  std::vector<TraceRow> rows;
  while (std::getline(f, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (starts_with(line, kPlanPrefix)) {  // a plan's hand path (TraceRow::plan_tcp of the row at its time)
        std::istringstream in(line.substr(std::string(kPlanPrefix).size()));
        std::vector<double> xyz;
        for (double x; in >> x;) xyz.push_back(x);
        if (!in.eof() || xyz.size() < 4 || (xyz.size() - 1) % 3 != 0)
          return at(line_no, "plan") + "expected the time and x y z triples";
        PlanLine p{xyz[0], line_no, {}};
        for (std::size_t i = 1; i + 2 < xyz.size(); i += 3) p.path.emplace_back(xyz[i], xyz[i + 1], xyz[i + 2]);
        plans.push_back(std::move(p));
        continue;
      }
      if (line == kMetaTag) {
        meta.present = true;
      } else if (!meta.present) {
        continue;  // a foreign comment line
      } else if (starts_with(line, kMethodKey)) {
        meta.method = line.substr(std::string(kMethodKey).size());
        if (!parse_method(meta.method)) return at(line_no, "method") + "unknown method '" + meta.method + "'";
      } else if (starts_with(line, kScenarioPrefix)) {
        if (scenario_first_line == 0) scenario_first_line = line_no;
        scenario_text += line.substr(std::string(kScenarioPrefix).size()) + "\n";
      } else if (starts_with(line, kConfigPrefix)) {
        meta.config_text += line.substr(std::string(kConfigPrefix).size()) + "\n";
      } else {
        return at(line_no, "meta") + "unknown meta line '" + line + "'";
      }
      continue;
    }
    const auto fields = split_commas(line);
    if (fields.size() < n_columns)
      return at(line_no, "row") + "expected " + std::to_string(n_columns) + " fields, got " +
             std::to_string(fields.size());
    double v[64] = {};
    for (std::size_t i = 0; i < n_columns; ++i) {
      const std::string& x = fields[i];
      char* end = nullptr;
      errno = 0;
      v[i] = std::strtod(x.c_str(), &end);
      if (x.empty() || end != x.c_str() + x.size() || errno == ERANGE)
        return at(line_no, columns[i]) + "expected a number, got '" + x + "'";
    }
    auto integer = [&](std::size_t i, int lo, int hi, int& out) -> std::string {
      const double d = v[i];
      if (d != static_cast<double>(static_cast<long long>(d)) || d < lo || d > hi)
        return at(line_no, columns[i]) + "expected an integer in [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "], got '" + fields[i] + "'";
      out = static_cast<int>(d);
      return "";
    };
    TraceRow r;
    std::size_t k = 0;
    r.t_s = v[k++];
    if (auto e = integer(k++, 0, 255, r.state); !e.empty()) return e;
    r.tick_us = v[k++];
    for (int i = 0; i < 7; ++i) r.q(i) = v[k++];
    for (int i = 0; i < 7; ++i) r.q_cmd(i) = v[k++];
    for (int i = 0; i < 3; ++i) r.tcp(i) = v[k++];
    for (int i = 0; i < 3; ++i) r.ball(i) = v[k++];
    if (auto e = integer(k++, 0, 255, r.ball_phase); !e.empty()) return e;
    int has = 0;
    if (auto e = integer(k++, 0, 1, has); !e.empty()) return e;
    r.has_intercept = has != 0;
    for (int i = 0; i < 3; ++i) r.intercept(i) = v[k++];
    r.intercept_t_s = v[k++];
    r.max_kl = v[k++];
    for (int i = 0; i < 7 && k < n_columns; ++i) r.cmd(i) = v[k++];
    for (int i = 0; i < 6 && k < n_columns; ++i) {
      r.intercept_cov(kCovRow[i], kCovCol[i]) = v[k];
      r.intercept_cov(kCovCol[i], kCovRow[i]) = v[k++];
    }
    rows.push_back(r);
  }
  // each plan line belongs to the row of its time (rows and plan lines are in time order)
  std::size_t row = 0;
  for (auto& p : plans) {
    while (row < rows.size() && rows[row].t_s < p.t_s - 1e-6) ++row;
    if (row == rows.size() || std::abs(rows[row].t_s - p.t_s) > 1e-6)
      return at(p.line, "plan") + "no row at its time " + std::to_string(p.t_s);
    rows[row].plan_tcp = std::move(p.path);
  }
  if (meta.present) {
    if (meta.method.empty()) return at(line_no, "method") + "missing in the meta lines";
    if (scenario_text.empty()) return at(line_no, "scenario") + "missing in the meta lines";
    const std::string err = sim::parse_scenario(scenario_text, path, meta.scenario);
    if (!err.empty()) return shift_line(err, path, scenario_first_line - 1);
    if (meta.scenario.throws.size() != 1)
      return at(scenario_first_line, "scenario.throws") + "expected exactly one throw, got " +
             std::to_string(meta.scenario.throws.size());
  }
  rows_out = std::move(rows);
  meta_out = std::move(meta);
  return "";
}

std::string config_from_trace_meta(const TraceMeta& meta, const std::string& config_text,
                                   const std::string& config_source, CatchConfig& out) {
  CatchConfig c = default_catch_config();
  if (!config_text.empty()) {
    const std::string err = parse_catch_config(config_text, config_source, c);
    if (!err.empty()) return err;
  }
  c.sim = meta.scenario.apply(c.sim);
  c.duration_s = meta.scenario.duration_s;
  out = c;
  return "";
}

std::string write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows) {
  return write_trace_csv(path, rows, nullptr);
}

std::string write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows, const TraceMeta* meta) {
  std::ostringstream f;
  const std::vector<std::string> columns = trace_columns(true, true);
  for (std::size_t i = 0; i < columns.size(); ++i) f << (i == 0 ? "" : ",") << columns[i];
  f << '\n';
  if (meta != nullptr) write_trace_meta(f, *meta);  // comment lines, columns unchanged
  char buf[64];
  // the plans' hand paths, before the rows, so that every line after the comment block is a row
  for (const auto& r : rows) {
    if (r.plan_tcp.empty()) continue;
    std::snprintf(buf, sizeof buf, "%.6f", r.t_s);
    f << kPlanPrefix << buf;
    for (const auto& p : r.plan_tcp)
      for (int i = 0; i < 3; ++i) {
        std::snprintf(buf, sizeof buf, " %.6g", p(i));  // micrometres: finer than any plot shows
        f << buf;
      }
    f << '\n';
  }
  auto num = [&](double x) {
    std::snprintf(buf, sizeof buf, "%.9g", x);
    f << ',' << buf;
  };
  for (const auto& r : rows) {
    const std::vector<double> v = trace_row_values(r);
    std::snprintf(buf, sizeof buf, "%.6f", v[0]);  // t_s: microseconds, fixed (ticks are exact there)
    f << buf;
    for (std::size_t i = 1; i < v.size(); ++i) num(v[i]);  // integers print as integers under %.9g
    f << '\n';
  }
  return write_file_atomically(path, f.str());
}

}  // namespace retro::tools
