// `retro sweep`: Monte Carlo over randomized throws x methods x a parameter grid, one CSV table.
//
//   retro sweep --throws 20 --seed 3 -o out/sweep.csv                     20 throws x the 5 methods
//   retro sweep --throws 20 --kl-threshold 0.1,0.5,2 --methods retro,oracle -o out/kl.csv
//   retro sweep --throws 100 --horizon 25,50,100 -o out/hz.csv              the planner's T
//   retro sweep --throws 200 --jobs 2 --shard 0/2 -o a.csv   (and --shard 1/2 -o b.csv elsewhere)
//   retro sweep merge a.csv b.csv -o all.csv
//   retro sweep --throws 200 --resume -o out/sweep.csv     after Ctrl-C, scancel or a kill: run the rest
//
// The throws are exactly those of `retro sim --random N --seed S` (the same generator, in the same order,
// run seed S + i for throw i). Every run builds its own world (arm model, planner, controller, plant), so
// runs share no mutable state and a table does not depend on --jobs (apart from the measured compute
// times). The planner's horizon T (planner.horizon_steps) takes the values the tools are built for
// (kCatchHorizons); each is a parameter point, so every T has its own oracle rows and regret.
// Rows are appended to the table as runs end (a kill loses no finished run), and the complete table is
// rewritten in job order at the end; host_tools/cluster/ runs the shards on Slurm or GNU parallel.
#include <CLI/CLI.hpp>

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "retro/hal/linux/ball_packet.hpp"
#include "retro_tools/atomic_file.hpp"
#include "retro_tools/batch_run.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/command.hpp"
#include "retro_tools/progress.hpp"
#include "retro_tools/sweep_table.hpp"

namespace {

using retro::tools::CatchConfig;
using retro::tools::SweepRow;

constexpr const char* kAllMethods[] = {"oracle", "multi_run_ddp", "warm_start_mpc", "retro_paper", "retro_sensitivity"};

struct Point {
  CatchConfig cfg;
  double kl_threshold = 0, eta = 0, noise_std_m = 0;
  int horizon_steps = 0;
};

struct Job {
  std::uint64_t index = 0;
  std::uint32_t point = 0;
  std::uint32_t throw_index = 0;
  retro::control::Method method{};
};

// "i/N" with 0 <= i < N.
bool parse_shard(const std::string& s, std::uint64_t& i, std::uint64_t& n) {
  const auto slash = s.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 >= s.size()) return false;
  try {
    std::size_t a = 0, b = 0;
    const std::string si = s.substr(0, slash), sn = s.substr(slash + 1);
    if (si[0] == '-' || sn[0] == '-') return false;
    i = std::stoull(si, &a);
    n = std::stoull(sn, &b);
    if (a != si.size() || b != sn.size()) return false;
  } catch (const std::exception&) {
    return false;
  }
  return n >= 1 && i < n;
}

void print_method_summary(const std::vector<SweepRow>& rows) {
  std::map<std::string, std::pair<int, int>> per_method;  // caught, total
  std::map<std::string, int> within;                       // caught within the Panda's limits
  std::map<std::string, std::map<std::string, int>> stops;  // safe stops per reason
  std::vector<std::string> order;
  for (const auto& r : rows) {
    auto [it, inserted] = per_method.emplace(r.summary.method, std::pair<int, int>{0, 0});
    if (inserted) order.push_back(r.summary.method);
    it->second.second += 1;
    it->second.first += r.summary.caught ? 1 : 0;
    if (r.summary.caught && retro::tools::within_panda_limits(r.summary)) ++within[r.summary.method];
    if (r.summary.status.rfind("safe_stop:", 0) == 0) ++stops[r.summary.method][r.summary.status.substr(10)];
  }
  for (const auto& m : order) {
    const auto& [c, n] = per_method[m];
    std::printf("  %-18s caught %d of %d (%.1f%%), %d of them within the Panda's limits", m.c_str(), c, n,
                100.0 * c / n, within[m]);
    for (const auto& [reason, count] : stops[m]) std::printf("; safe stop %s: %d", reason.c_str(), count);
    std::printf("\n");
  }
}

// Set by SIGINT / SIGTERM: the sweep starts no further run, the running ones end and keep their rows.
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "g_stop is set in a signal handler");

extern "C" void on_stop_signal(int) { g_stop.store(true); }

// SIGINT and SIGTERM (Ctrl-C, scancel, a scheduler's time limit) stop the sweep cleanly while it runs;
// SA_RESETHAND makes a second one act as usual (the rows appended so far are on disk either way).
class StopOnSignals {
 public:
  StopOnSignals() {
    struct sigaction sa{};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopOnSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;

 private:
  struct sigaction old_int_{}, old_term_{};
};

template <class T>
std::string joined(const std::vector<T>& values) {
  std::string s;
  char buf[64];
  for (const auto& v : values) {
    if constexpr (std::is_same_v<T, std::string>) {
      s += (s.empty() ? "" : ",") + v;
    } else {
      std::snprintf(buf, sizeof buf, "%.17g", static_cast<double>(v));
      s += (s.empty() ? "" : ",") + std::string(buf);
    }
  }
  return s;
}

// The parameters line of the table: everything that decides which runs the jobs are (the config file
// by its CRC-32 and size, since its text may set any value), so that --resume and merge can tell a table
// of another sweep.
std::string sweep_params(int throws, std::uint64_t seed, const std::vector<std::string>& methods,
                         const std::vector<double>& kl, const std::vector<double>& eta,
                         const std::vector<double>& noise, const std::vector<int>& horizon,
                         const std::string& config_path, std::size_t total_jobs, std::uint64_t shard_i,
                         std::uint64_t shard_n) {
  std::string config = "defaults";
  if (!config_path.empty()) {
    std::ifstream f(config_path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string text = ss.str();
    char buf[64];
    std::snprintf(buf, sizeof buf, "crc32:%08x/%zu",
                  retro::hal::crc32_ieee(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()),
                  text.size());
    config = buf;
  }
  std::string p = "throws=" + std::to_string(throws) + " seed=" + std::to_string(seed) + " methods=" +
                  joined(methods) + " kl_threshold=" + joined(kl) + " eta=" + joined(eta) + " noise_std_m=" +
                  joined(noise) + " horizon_steps=" + joined(horizon) + " config=" + config +
                  " jobs=" + std::to_string(total_jobs);
  if (shard_n > 1) p += " shard=" + std::to_string(shard_i) + "/" + std::to_string(shard_n);
  return p;
}

int run_merge(const std::vector<std::string>& inputs, const std::string& output) {
  std::vector<SweepRow> rows;
  std::string params;
  std::string err = retro::tools::merge_sweep_tables(inputs, rows, &params);
  if (err.empty()) err = retro::tools::write_sweep_table(output, rows, params);
  if (!err.empty()) {
    std::fprintf(stderr, "retro sweep merge: %s\n", err.c_str());
    return 1;
  }
  std::printf("wrote %s: %zu rows from %zu tables\n", output.c_str(), rows.size(), inputs.size());
  print_method_summary(rows);
  // the parameters line knows how many jobs the whole sweep has: say when shards are missing or partial
  const auto at = params.find("jobs=");
  if (at != std::string::npos && (at == 0 || params[at - 1] == ' ')) {
    const unsigned long long want = std::strtoull(params.c_str() + at + 5, nullptr, 10);
    if (want != rows.size())
      std::fprintf(stderr, "retro sweep merge: %s holds %zu of the sweep's %llu jobs (a shard missing or not "
                   "finished? `retro sweep ... --resume` completes a shard)\n", output.c_str(), rows.size(), want);
  }
  return 0;
}

int run_sweep(int argc, char** argv) {
  CLI::App app{
      "Monte Carlo over randomized throws x methods x a parameter grid; one CSV row per throw x method x point.\n"
      "The throws are those of `retro sim --random N --seed S`. Parameter lists are comma separated; their\n"
      "Cartesian product is the grid (a parameter not given keeps the config's value). --horizon sweeps the\n"
      "planner's T (planner.horizon_steps, knots): the values the planner is built for, " +
          retro::tools::catch_horizons_text() +
          ".\nRegret is against the oracle at the same grid point (the same T). The table is the same for any\n"
          "--jobs (except the measured compute times tick_us_median, tick_us_max, compute_ms_total). Combine\n"
          "shards with `retro sweep merge`. Nothing is lost: every finished run is a row on disk; SIGINT or\n"
          "SIGTERM stops after the running runs (exit 130), and --resume runs what is missing. A run that\n"
          "fails is a row whose status says why (run_failed: ...).",
      "retro sweep"};
  std::string config_path, output, shard_text;
  int throws = 10;
  unsigned jobs = 1;
  std::uint64_t seed = 0;
  std::vector<std::string> method_names;
  std::vector<double> kl_values, eta_values, noise_values;
  std::vector<int> horizon_values;
  bool progress = false, resume = false;
  app.add_option("--config", config_path, "YAML config (default: the built-in defaults, host_tools/configs/default.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--throws", throws, "number of randomized throws (default 10)")->check(CLI::Range(1, 1000000));
  auto* seed_opt = app.add_option("--seed", seed, "seed of the throw generator; throw i runs with seed + i (default: the config's)");
  app.add_option("--methods", method_names,
                 "comma-separated methods (default: oracle,multi_run_ddp,warm_start_mpc,retro_paper,retro_sensitivity);"
                 " regret needs oracle")
      ->delimiter(',');
  app.add_option("--kl-threshold", kl_values, "controller.kl_threshold values (lambda, nats), e.g. 0.1,0.5,2")
      ->delimiter(',');
  app.add_option("--eta", eta_values, "planner.retro_paper.eta values (temperature of the paper form)")->delimiter(',');
  app.add_option("--noise-std", noise_values, "camera.noise_std_m values (m, per-axis camera noise)")->delimiter(',');
  app.add_option("--horizon", horizon_values,
                 "planner.horizon_steps values (the plan's T, knots; built for " + retro::tools::catch_horizons_text() +
                     "), e.g. 25,50,100")
      ->delimiter(',');
  app.add_option("--jobs,-j", jobs, "runs in parallel (threads; default 1)")->check(CLI::Range(1u, 256u));
  app.add_option("--shard", shard_text, "i/N: run only the jobs with index % N == i (0 <= i < N)");
  app.add_option("-o,--output", output,
                 "the CSV table: rows are appended (and synced) as runs end, in the order they end; when all are "
                 "done the table is rewritten in job order with the regret (atomically)");
  app.add_flag("--resume", resume,
               "keep the rows already in -o (a killed or interrupted sweep) and run only the missing jobs; the "
               "table must be of the same sweep (its parameters line); without the file: start afresh");
  app.add_flag("--progress", progress,
               "progress line on stderr (done/total, rate, time left) even when stderr is not a terminal");
  auto* merge = app.add_subcommand("merge", "combine shard tables: retro sweep merge a.csv b.csv -o all.csv");
  std::vector<std::string> merge_inputs;
  std::string merge_output;
  merge->add_option("tables", merge_inputs, "shard tables written by retro sweep --shard")->required()->check(CLI::ExistingFile);
  merge->add_option("-o,--output", merge_output, "the merged table")->required();
  CLI11_PARSE(app, argc, argv);
  if (merge->parsed()) return run_merge(merge_inputs, merge_output);
  if (output.empty()) {
    std::fprintf(stderr, "retro sweep: -o/--output: required (the CSV table to write)\n");
    return 1;
  }
  std::uint64_t shard_i = 0, shard_n = 1;
  if (!shard_text.empty() && !parse_shard(shard_text, shard_i, shard_n)) {
    std::fprintf(stderr, "retro sweep: --shard: expected i/N with 0 <= i < N, got '%s'\n", shard_text.c_str());
    return 1;
  }

  CatchConfig base = retro::tools::default_catch_config();
  if (!config_path.empty()) {
    const std::string err = retro::tools::load_catch_config(config_path, base);
    if (!err.empty()) {
      std::fprintf(stderr, "retro sweep: %s\n", err.c_str());
      return 1;
    }
  }
  std::vector<retro::control::Method> methods;
  if (method_names.empty()) method_names.assign(std::begin(kAllMethods), std::end(kAllMethods));
  for (const auto& name : method_names) {
    const auto m = retro::tools::parse_method(name);
    if (!m) {
      std::fprintf(stderr,
                   "retro sweep: --methods: unknown method '%s' (oracle, multi_run_ddp, warm_start_mpc, retro_paper, "
                   "retro_sensitivity)\n",
                   name.c_str());
      return 1;
    }
    if (std::find(methods.begin(), methods.end(), *m) != methods.end()) {
      std::fprintf(stderr, "retro sweep: --methods: '%s' given twice\n", name.c_str());
      return 1;
    }
    methods.push_back(*m);
  }
  if (kl_values.empty()) kl_values.push_back(base.controller.kl_threshold);
  if (eta_values.empty()) eta_values.push_back(base.planner.paper.eta);
  if (noise_values.empty()) noise_values.push_back(base.sim.camera.noise_std_m);
  if (horizon_values.empty()) horizon_values.push_back(base.horizon_steps);

  // the grid: every combination, kl_threshold slowest, the horizon fastest (one T: the points of before)
  std::vector<Point> points;
  for (double kl : kl_values)
    for (double eta : eta_values)
      for (double noise : noise_values)
        for (int horizon : horizon_values) {
          Point p;
          p.cfg = base;
          std::string err = retro::tools::set_config_number("--kl-threshold", "controller.kl_threshold", kl, p.cfg);
          if (err.empty()) err = retro::tools::set_config_number("--eta", "planner.retro_paper.eta", eta, p.cfg);
          if (err.empty()) err = retro::tools::set_config_number("--noise-std", "camera.noise_std_m", noise, p.cfg);
          if (err.empty()) err = retro::tools::set_config_number("--horizon", "planner.horizon_steps", horizon, p.cfg);
          if (!err.empty()) {
            std::fprintf(stderr, "retro sweep: %s\n", err.c_str());
            return 1;
          }
          p.kl_threshold = kl;
          p.eta = eta;
          p.noise_std_m = noise;
          p.horizon_steps = horizon;
          points.push_back(std::move(p));
        }

  // the throws of `retro sim --random N --seed S`
  const std::uint64_t base_seed = seed_opt->count() > 0 ? seed : base.seed;
  const std::vector<retro::sim::BallThrow> throw_list = retro::tools::random_throws(base, base_seed, throws);

  // jobs: point-major, then throw, then method; the shard keeps every N-th
  std::vector<Job> job_list;
  for (std::uint32_t p = 0; p < points.size(); ++p)
    for (std::uint32_t t = 0; t < throw_list.size(); ++t)
      for (const auto m : methods) {
        Job j;
        j.index = job_list.size();
        j.point = p;
        j.throw_index = t;
        j.method = m;
        job_list.push_back(j);
      }
  const std::size_t total_jobs = job_list.size();
  auto row_of = [&](const Job& j) {
    SweepRow r;
    r.job = j.index;
    r.point = j.point;
    r.throw_index = j.throw_index;
    r.seed = base_seed + j.throw_index;
    r.kl_threshold = points[j.point].kl_threshold;
    r.eta = points[j.point].eta;
    r.noise_std_m = points[j.point].noise_std_m;
    r.horizon_steps = points[j.point].horizon_steps;
    r.summary.method = retro::control::to_string(j.method);
    return r;
  };
  const std::string params = sweep_params(throws, base_seed, method_names, kl_values, eta_values, noise_values,
                                          horizon_values, config_path, total_jobs, shard_i, shard_n);

  // the rows already in the table (--resume): each must be the job of this sweep it says it is
  std::vector<SweepRow> rows;
  std::vector<bool> have(total_jobs, false);
  if (retro::tools::sweep_table_in_use(output)) {
    std::fprintf(stderr, "retro sweep: -o: %s: another retro sweep is writing this table\n", output.c_str());
    return 1;
  }
  const bool resuming = resume && access(output.c_str(), F_OK) == 0;
  if (resuming) {
    bool dropped = false;
    std::string err = retro::tools::drop_partial_last_line(output, dropped);
    std::string table_params;
    if (err.empty()) err = retro::tools::read_sweep_table(output, rows, &table_params);
    if (err.empty() && table_params != params)
      err = output + ": --resume: the table is of another sweep (its parameters: \"" + table_params +
            "\"; this sweep's: \"" + params + "\")";
    for (std::size_t k = 0; err.empty() && k < rows.size(); ++k) {
      const SweepRow& r = rows[k];
      const std::string at = output + ":" + std::to_string(r.source_line) + ": job: ";
      if (r.job >= total_jobs || r.job % shard_n != shard_i) {
        err = at + "job " + std::to_string(r.job) + " is not a job of this sweep";
      } else if (have[r.job]) {
        err = at + "job " + std::to_string(r.job) + " appears twice";
      } else {
        const SweepRow want = row_of(job_list[r.job]);
        if (r.point != want.point || r.throw_index != want.throw_index || r.seed != want.seed ||
            r.summary.method != want.summary.method || r.horizon_steps != want.horizon_steps)
          err = at + "job " + std::to_string(r.job) + " is another run than this sweep's job " + std::to_string(r.job);
      }
      if (err.empty()) have[r.job] = true;
    }
    if (!err.empty()) {
      std::fprintf(stderr, "retro sweep: %s\n", err.c_str());
      return 1;
    }
    if (dropped) std::fprintf(stderr, "retro sweep: %s: dropped a partial last row\n", output.c_str());
  } else {
    // a new table: the header and the parameters line, then the rows as they come
    const std::string err = retro::tools::write_file_atomically(output, retro::tools::sweep_table_head(params));
    if (!err.empty()) {
      std::fprintf(stderr, "retro sweep: -o: %s\n", err.c_str());
      return 1;
    }
  }
  const std::size_t resumed = rows.size();
  std::vector<Job> todo;
  std::size_t mine = 0;
  for (const auto& j : job_list)
    if (j.index % shard_n == shard_i) {
      ++mine;
      if (!have[j.index]) todo.push_back(j);
    }

  std::vector<retro::tools::BatchJob> batch;
  for (const auto& j : todo)
    batch.push_back({&points[j.point].cfg, throw_list[j.throw_index], base_seed + j.throw_index, j.method,
                     "random#" + std::to_string(j.throw_index)});
  retro::tools::SweepTableAppender table;
  if (const std::string err = table.open(output); !err.empty()) {
    std::fprintf(stderr, "retro sweep: -o: %s\n", err.c_str());
    return 1;
  }
  const unsigned n_threads = std::max(1u, std::min<unsigned>(jobs, static_cast<unsigned>(std::max<std::size_t>(todo.size(), 1))));
  retro::tools::ProgressLine line("retro sweep", "runs", todo.size(), progress);
  std::string append_error;
  retro::tools::BatchControl control;
  control.threads = n_threads;
  control.stop = &g_stop;
  control.on_result = [&](std::size_t k, retro::tools::ThrowSummary&& s) {
    SweepRow r = row_of(todo[k]);
    r.summary = std::move(s);
    if (append_error.empty()) {
      append_error = table.append(r);
      if (!append_error.empty()) g_stop.store(true);  // a row that cannot be kept: stop running
    }
    rows.push_back(std::move(r));
  };
  control.progress = [&](std::size_t d) { line.update(d); };
  g_stop.store(false);
  StopOnSignals signals;
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t ran = retro::tools::run_batch(batch, control);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  line.finish(ran);  // the table stays open (locked) until it is rewritten below
  if (!append_error.empty()) {
    std::fprintf(stderr, "retro sweep: -o: %s (the rows before it are kept; --resume runs the rest)\n",
                 append_error.c_str());
    return 2;
  }
  if (ran < todo.size()) {
    std::fprintf(stderr,
                 "retro sweep: interrupted: %s holds %zu of %zu runs%s; the same command with --resume runs the "
                 "other %zu\n",
                 output.c_str(), rows.size(), mine, shard_n > 1 ? " of this shard" : "", mine - rows.size());
    return 130;
  }
  // complete: the table in job order, with the regret, replaces the appended one
  std::sort(rows.begin(), rows.end(), [](const SweepRow& a, const SweepRow& b) { return a.job < b.job; });
  retro::tools::fill_regret(rows);
  const std::string err = retro::tools::write_sweep_table(output, rows, params);
  if (!err.empty()) {
    std::fprintf(stderr, "retro sweep: -o: %s\n", err.c_str());
    return 1;
  }
  int failures = 0;
  for (const auto& r : rows)
    if (r.summary.status.rfind("plant_failure", 0) == 0 || r.summary.status.rfind("invalid", 0) == 0 ||
        retro::tools::is_failed_run(r.summary))
      ++failures;
  std::printf("wrote %s: %zu rows (%zu throws x %zu methods x %zu points", output.c_str(), rows.size(),
              throw_list.size(), methods.size(), points.size());
  if (shard_n > 1)
    std::printf(", shard %llu/%llu of %zu jobs", static_cast<unsigned long long>(shard_i),
                static_cast<unsigned long long>(shard_n), total_jobs);
  if (resumed > 0) std::printf(", %zu of them from the resumed table", resumed);
  std::printf("), wall %.2f s with --jobs %u\n", wall_s, n_threads);
  print_method_summary(rows);
  if (failures > 0) {
    std::fprintf(stderr, "retro sweep: %d runs failed (see the status column)\n", failures);
    return 2;
  }
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(sweep, "Monte Carlo over throws x methods x parameters -> CSV table (--jobs, --shard, --resume, merge)",
                   run_sweep)
