// The `retro sweep` table (see retro_tools/sweep_table.hpp).
#include "retro_tools/sweep_table.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "retro_tools/atomic_file.hpp"

namespace retro::tools {
namespace {

std::string quote(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return q + "\"";
}

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// Splits one CSV line (RFC 4180 quoting within a line). False on an unterminated quote.
bool split_csv(const std::string& line, std::vector<std::string>& out) {
  out.clear();
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return !quoted;
}

struct FieldError {
  std::string message;
};

class RowReader {
 public:
  RowReader(const std::string& path, int line, const std::vector<std::string>& names,
            const std::vector<std::string>& fields)
      : path_(path), line_(line), names_(names), fields_(fields) {}
  [[nodiscard]] std::string where(std::size_t i) const {
    return path_ + ":" + std::to_string(line_) + ": " + names_[i] + ": ";
  }
  double number(std::size_t i) {
    const std::string& x = fields_[i];
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(x.c_str(), &end);
    if (x.empty() || end != x.c_str() + x.size() || errno == ERANGE || std::isnan(v))
      throw FieldError{where(i) + "expected a number, got '" + x + "'"};
    return v;
  }
  std::optional<double> optional_number(std::size_t i) {
    if (fields_[i].empty()) return std::nullopt;
    return number(i);
  }
  std::uint64_t unsigned_integer(std::size_t i, std::uint64_t max) {
    const std::string& x = fields_[i];
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(x.c_str(), &end, 10);
    if (x.empty() || x[0] == '-' || x[0] == '+' || end != x.c_str() + x.size() || errno == ERANGE || v > max)
      throw FieldError{where(i) + "expected an integer in [0, " + std::to_string(max) + "], got '" + x + "'"};
    return v;
  }
  const std::string& text(std::size_t i) const { return fields_[i]; }

 private:
  const std::string& path_;
  int line_;
  const std::vector<std::string>& names_;
  const std::vector<std::string>& fields_;
};

}  // namespace

// Where horizon_steps sits in sweep_columns (with the other parameter columns).
constexpr std::size_t kHorizonColumn = 8;
constexpr std::size_t kPeakColumns = 6;  // the measured peaks: the last columns (sweep_columns)

std::vector<std::string> legacy_sweep_columns() {
  std::vector<std::string> c = sweep_columns();
  c.erase(c.begin() + static_cast<std::ptrdiff_t>(kHorizonColumn));
  return c;
}

namespace {
// The same columns without the measured peaks (tables written before them end at `status`).
std::vector<std::string> without_peaks(std::vector<std::string> c) {
  c.resize(c.size() - kPeakColumns);
  return c;
}
}  // namespace

std::vector<std::string> sweep_columns() {
  return {"job",          "point",        "throw",          "seed",
          "method",       "kl_threshold", "eta",            "noise_std_m",
          "horizon_steps", "scenario",     "caught",       "miss_distance_m", "intercept_time_s",
          "adjustments",  "replans",      "tick_us_median", "tick_us_max",
          "compute_ms_total", "regret",   "control_cost_difference", "cost",
          "control_cost", "relative_speed_mps", "controller_state", "status",
          "peak_tcp_speed_mps", "peak_elbow_speed_mps", "peak_joint_velocity_fraction",
          "peak_joint_torque_fraction", "peak_tracking_error_rad", "peak_external_torque_nm"};
}

std::string sweep_table_head(const std::string& params) {
  std::string h;
  const auto cols = sweep_columns();
  for (std::size_t i = 0; i < cols.size(); ++i) h += (i ? "," : "") + cols[i];
  h += '\n';
  if (!params.empty()) h += std::string(kSweepParamsTag) + " " + params + "\n";
  return h;
}

std::string sweep_table_row(const SweepRow& r) {
  const ThrowSummary& s = r.summary;
  std::ostringstream f;
  f << r.job << ',' << r.point << ',' << r.throw_index << ',' << r.seed << ',' << quote(s.method) << ','
    << num(r.kl_threshold) << ',' << num(r.eta) << ',' << num(r.noise_std_m) << ',' << r.horizon_steps << ','
    << quote(s.scenario) << ',' << (s.caught ? 1 : 0) << ',' << num(s.miss_distance_m) << ','
    << num(s.intercept_time_s) << ',' << s.adjustments << ',' << s.replans << ',' << num(s.tick_us_median) << ','
    << num(s.tick_us_max) << ',' << num(s.compute_ms_total) << ',' << (s.regret ? num(*s.regret) : "") << ','
    << (s.control_cost_difference ? num(*s.control_cost_difference) : "") << ',' << num(s.cost) << ','
    << num(s.control_cost) << ',' << num(s.relative_speed_mps) << ',' << quote(s.controller_state) << ','
    << quote(s.status) << ',' << num(s.peak_tcp_speed_mps) << ',' << num(s.peak_elbow_speed_mps) << ','
    << num(s.peak_joint_velocity_fraction) << ',' << num(s.peak_joint_torque_fraction) << ','
    << num(s.peak_tracking_error_rad) << ',' << num(s.peak_external_torque_nm) << '\n';
  return f.str();
}

std::string write_sweep_table(const std::string& path, const std::vector<SweepRow>& rows, const std::string& params) {
  std::string text = sweep_table_head(params);
  for (const auto& r : rows) text += sweep_table_row(r);
  return write_file_atomically(path, text);
}

std::string SweepTableAppender::open(const std::string& path) {
  close();
  path_ = path;
  fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) return path + ": cannot open the sweep table to append: " + std::strerror(errno);
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    close();
    return path + (e == EWOULDBLOCK ? ": another retro sweep is writing this table"
                                    : ": cannot lock the sweep table: " + std::string(std::strerror(e)));
  }
  return "";
}

bool sweep_table_in_use(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool busy = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // releases the probe's lock
  return busy;
}

std::string SweepTableAppender::append(const SweepRow& row) {
  if (fd_ < 0) return path_ + ": the sweep table is not open";
  // one write() per row: a row is on disk whole or not at all (a torn last line, possible only when the
  // machine stops mid-write, is dropped by drop_partial_last_line)
  const std::string line = sweep_table_row(row);
  std::size_t off = 0;
  while (off < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + off, line.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return path_ + ": cannot append a row: " + std::strerror(n == 0 ? EIO : errno);
    off += static_cast<std::size_t>(n);
  }
  if (::fdatasync(fd_) != 0) return path_ + ": cannot sync a row: " + std::strerror(errno);
  return "";
}

void SweepTableAppender::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::string drop_partial_last_line(const std::string& path, bool& dropped) {
  dropped = false;
  std::ifstream f(path, std::ios::binary);
  if (!f) return path + ": cannot open the sweep table";
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  if (text.empty() || text.back() == '\n') return "";
  const auto last = text.find_last_of('\n');
  const off_t keep = last == std::string::npos ? 0 : static_cast<off_t>(last + 1);
  if (::truncate(path.c_str(), keep) != 0) return path + ": cannot drop the partial last line: " + std::strerror(errno);
  dropped = true;
  return "";
}

std::string read_sweep_table(const std::string& path, std::vector<SweepRow>& rows_out, std::string* params_out) {
  std::ifstream f(path);
  if (!f) return path + ": cannot open the sweep table";
  std::string line;
  std::vector<std::string> fields;
  if (!std::getline(f, line)) return path + ":1: header: empty file (expected the sweep table header)";
  if (!split_csv(line, fields)) return path + ":1: header: unterminated quote";
  // a table from before horizon_steps: the same columns without it; anything else is checked against
  // (and its messages name) the current columns
  // and a table from before the measured peaks: the same without the last kPeakColumns (read as 0)
  const bool pre_peak = fields == without_peaks(sweep_columns()) || fields == without_peaks(legacy_sweep_columns());
  const bool legacy = fields == legacy_sweep_columns() || fields == without_peaks(legacy_sweep_columns());
  const auto base = legacy ? legacy_sweep_columns() : sweep_columns();
  const auto cols = pre_peak ? without_peaks(base) : base;
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (i >= fields.size())
      return path + ":1: header: missing column '" + cols[i] + "' (column " + std::to_string(i + 1) + ")";
    if (fields[i] != cols[i])
      return path + ":1: header: expected column '" + cols[i] + "' (column " + std::to_string(i + 1) + "), got '" +
             fields[i] + "'";
  }
  if (fields.size() != cols.size())
    return path + ":1: header: " + std::to_string(fields.size()) + " columns, expected " +
           std::to_string(cols.size());
  std::vector<SweepRow> rows;
  std::string params;
  int line_no = 1;
  const std::string params_tag = std::string(kSweepParamsTag) + " ";
  while (std::getline(f, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '#') {  // the parameters line; other comment lines are skipped
      if (line.rfind(params_tag, 0) == 0) {
        if (!params.empty()) return path + ":" + std::to_string(line_no) + ": params: a second parameters line";
        params = line.substr(params_tag.size());
      }
      continue;
    }
    const std::string at = path + ":" + std::to_string(line_no) + ": ";
    if (!split_csv(line, fields)) return at + "row: unterminated quote";
    if (fields.size() != cols.size())
      return at + "row: expected " + std::to_string(cols.size()) + " fields, got " + std::to_string(fields.size());
    RowReader rd(path, line_no, cols, fields);
    SweepRow r;
    ThrowSummary& s = r.summary;
    try {
      std::size_t k = 0;
      r.job = rd.unsigned_integer(k++, UINT64_MAX);
      r.point = static_cast<std::uint32_t>(rd.unsigned_integer(k++, UINT32_MAX));
      r.throw_index = static_cast<std::uint32_t>(rd.unsigned_integer(k++, UINT32_MAX));
      r.seed = rd.unsigned_integer(k++, UINT64_MAX);
      s.method = rd.text(k);
      if (!parse_method(s.method)) throw FieldError{rd.where(k) + "unknown method '" + s.method + "'"};
      ++k;
      r.kl_threshold = rd.number(k++);
      r.eta = rd.number(k++);
      r.noise_std_m = rd.number(k++);
      // any T is readable (a table may come from a build with other kCatchHorizons); 0 is never a plan
      if (!legacy) {
        r.horizon_steps = static_cast<int>(rd.unsigned_integer(k, 1000000));
        if (r.horizon_steps < 1) throw FieldError{rd.where(k) + "expected at least 1 knot, got 0"};
        ++k;
      }
      s.scenario = rd.text(k++);
      s.caught = rd.unsigned_integer(k++, 1) == 1;
      s.miss_distance_m = rd.number(k++);
      s.intercept_time_s = rd.number(k++);
      s.adjustments = static_cast<std::uint32_t>(rd.unsigned_integer(k++, UINT32_MAX));
      s.replans = static_cast<std::uint32_t>(rd.unsigned_integer(k++, UINT32_MAX));
      s.tick_us_median = rd.number(k++);
      s.tick_us_max = rd.number(k++);
      s.compute_ms_total = rd.number(k++);
      s.regret = rd.optional_number(k++);
      s.control_cost_difference = rd.optional_number(k++);
      s.cost = rd.number(k++);
      s.control_cost = rd.number(k++);
      s.relative_speed_mps = rd.number(k++);
      s.controller_state = rd.text(k++);
      s.status = rd.text(k++);
      if (!pre_peak) {
        s.peak_tcp_speed_mps = rd.number(k++);
        s.peak_elbow_speed_mps = rd.number(k++);
        s.peak_joint_velocity_fraction = rd.number(k++);
        s.peak_joint_torque_fraction = rd.number(k++);
        s.peak_tracking_error_rad = rd.number(k++);
        s.peak_external_torque_nm = rd.number(k++);
      }
    } catch (const FieldError& e) {
      return e.message;
    }
    r.source_line = line_no;
    rows.push_back(std::move(r));
  }
  rows_out = std::move(rows);
  if (params_out != nullptr) *params_out = params;
  return "";
}

void fill_regret(std::vector<SweepRow>& rows) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, const SweepRow*> oracle;
  for (const auto& r : rows)
    if (r.summary.method == control::to_string(control::Method::oracle)) oracle[{r.point, r.throw_index}] = &r;
  std::vector<std::pair<double, double>> values(rows.size());
  std::vector<bool> has(rows.size(), false);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto it = oracle.find({rows[i].point, rows[i].throw_index});
    if (it == oracle.end()) continue;
    has[i] = true;
    values[i] = {rows[i].summary.cost - it->second->summary.cost,
                 rows[i].summary.control_cost - it->second->summary.control_cost};
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    rows[i].summary.regret = has[i] ? std::optional<double>(values[i].first) : std::nullopt;
    rows[i].summary.control_cost_difference = has[i] ? std::optional<double>(values[i].second) : std::nullopt;
  }
}

std::string sweep_params_without_shard(const std::string& params) {
  std::istringstream in(params);
  std::string out;
  for (std::string token; in >> token;)
    if (token.rfind("shard=", 0) != 0) out += (out.empty() ? "" : " ") + token;
  return out;
}

std::string merge_sweep_tables(const std::vector<std::string>& paths, std::vector<SweepRow>& out,
                               std::string* params_out) {
  std::vector<SweepRow> all;
  std::map<std::uint64_t, std::string> seen;  // job -> the table that had it
  std::string common, common_from;
  for (const auto& p : paths) {
    std::vector<SweepRow> rows;
    std::string params;
    const std::string err = read_sweep_table(p, rows, &params);
    if (!err.empty()) return err;
    params = sweep_params_without_shard(params);
    if (!params.empty()) {
      if (common.empty()) {
        common = params;
        common_from = p;
      } else if (params != common) {
        return p + ": params: another sweep than " + common_from + " (\"" + params + "\" vs \"" + common + "\")";
      }
    }
    for (auto& r : rows) {
      const auto [it, inserted] = seen.emplace(r.job, p);
      if (!inserted)
        return p + ":" + std::to_string(r.source_line) + ": job: job " + std::to_string(r.job) +
               " appears twice (also in " + it->second + "): overlapping shards?";
      all.push_back(std::move(r));
    }
  }
  std::sort(all.begin(), all.end(), [](const SweepRow& a, const SweepRow& b) { return a.job < b.job; });
  fill_regret(all);
  out = std::move(all);
  if (params_out != nullptr) *params_out = common;
  return "";
}

}  // namespace retro::tools
