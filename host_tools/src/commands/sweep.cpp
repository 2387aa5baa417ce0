// `retro sweep`: Monte Carlo over randomized throws x methods x a parameter grid, one CSV table.
//
//   retro sweep --throws 20 --seed 3 -o out/sweep.csv                     20 throws x the 5 methods
//   retro sweep --throws 20 --kl-threshold 0.1,0.5,2 --methods retro,oracle -o out/kl.csv
//   retro sweep --throws 100 --horizon 25,50,100 -o out/hz.csv              the planner's T (issue #7)
//   retro sweep --throws 200 --jobs 2 --shard 0/2 -o a.csv   (and --shard 1/2 -o b.csv elsewhere)
//   retro sweep merge a.csv b.csv -o all.csv
//
// The throws are exactly those of `retro sim --random N --seed S` (the same generator, in the same order,
// run seed S + i for throw i). Every run builds its own world (arm model, planner, controller, plant), so
// runs share no mutable state and a table does not depend on --jobs (apart from the measured compute
// times). The planner's horizon T (planner.horizon_steps) takes the values the tools are built for
// (kCatchHorizons); each is a parameter point, so every T has its own oracle rows and regret.
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "retro_tools/batch_run.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/command.hpp"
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

int run_merge(const std::vector<std::string>& inputs, const std::string& output) {
  std::vector<SweepRow> rows;
  std::string err = retro::tools::merge_sweep_tables(inputs, rows);
  if (err.empty()) err = retro::tools::write_sweep_table(output, rows);
  if (!err.empty()) {
    std::fprintf(stderr, "retro sweep merge: %s\n", err.c_str());
    return 1;
  }
  std::printf("wrote %s: %zu rows from %zu tables\n", output.c_str(), rows.size(), inputs.size());
  print_method_summary(rows);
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
          "shards with `retro sweep merge`.",
      "retro sweep"};
  std::string config_path, output, shard_text;
  int throws = 10;
  unsigned jobs = 1;
  std::uint64_t seed = 0;
  std::vector<std::string> method_names;
  std::vector<double> kl_values, eta_values, noise_values;
  std::vector<int> horizon_values;
  bool progress = false;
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
  app.add_option("-o,--output", output, "the CSV table to write (temporary file, then renamed)");
  app.add_flag("--progress", progress, "progress line on stderr even when stderr is not a terminal");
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
  std::vector<Job> mine;
  for (const auto& j : job_list)
    if (j.index % shard_n == shard_i) mine.push_back(j);

  std::vector<retro::tools::BatchJob> batch;
  for (const auto& j : mine)
    batch.push_back({&points[j.point].cfg, throw_list[j.throw_index], base_seed + j.throw_index, j.method,
                     "random#" + std::to_string(j.throw_index)});
  const bool tty = isatty(fileno(stderr)) != 0;
  double last_print = -1e9;
  auto show = [&](std::size_t d, std::size_t n, double t) {
    if (!(tty ? t - last_print >= 0.25 || d == n : t - last_print >= 1.0 || d == n)) return;
    last_print = t;
    const double left = d > 0 ? t * static_cast<double>(n - d) / static_cast<double>(d) : 0.0;
    std::fprintf(stderr, "%sretro sweep: %zu/%zu runs (%.0f%%), %.1f s elapsed, about %.0f s left%s", tty ? "\r" : "",
                 d, n, n == 0 ? 100.0 : 100.0 * static_cast<double>(d) / static_cast<double>(n), t, left,
                 tty ? (d == n ? "\033[K\n" : "\033[K") : "\n");
  };
  const unsigned n_threads = std::max(1u, std::min<unsigned>(jobs, static_cast<unsigned>(std::max<std::size_t>(mine.size(), 1))));
  std::vector<retro::tools::ThrowSummary> summaries;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string run_err = retro::tools::run_batch(batch, n_threads, summaries,
                                                      progress || tty ? std::function<void(std::size_t, std::size_t, double)>(show) : nullptr);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!run_err.empty()) {
    std::fprintf(stderr, "retro sweep: %s (no table written)\n", run_err.c_str());
    return 2;
  }
  std::vector<SweepRow> rows(mine.size());
  for (std::size_t k = 0; k < mine.size(); ++k) {
    const Job& j = mine[k];
    SweepRow& r = rows[k];
    r.job = j.index;
    r.point = j.point;
    r.throw_index = j.throw_index;
    r.seed = base_seed + j.throw_index;
    r.kl_threshold = points[j.point].kl_threshold;
    r.eta = points[j.point].eta;
    r.noise_std_m = points[j.point].noise_std_m;
    r.horizon_steps = points[j.point].horizon_steps;
    r.summary = std::move(summaries[k]);
  }
  retro::tools::fill_regret(rows);
  const std::string err = retro::tools::write_sweep_table(output, rows);
  if (!err.empty()) {
    std::fprintf(stderr, "retro sweep: -o: %s\n", err.c_str());
    return 1;
  }
  int failures = 0;
  for (const auto& r : rows)
    if (r.summary.status.rfind("plant_failure", 0) == 0 || r.summary.status.rfind("invalid", 0) == 0) ++failures;
  std::printf("wrote %s: %zu rows (%zu throws x %zu methods x %zu points", output.c_str(), rows.size(),
              throw_list.size(), methods.size(), points.size());
  if (shard_n > 1)
    std::printf(", shard %llu/%llu of %zu jobs", static_cast<unsigned long long>(shard_i),
                static_cast<unsigned long long>(shard_n), total_jobs);
  std::printf("), wall %.2f s with --jobs %u\n", wall_s, n_threads);
  print_method_summary(rows);
  if (failures > 0) {
    std::fprintf(stderr, "retro sweep: %d runs failed (see the status column)\n", failures);
    return 2;
  }
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(sweep, "Monte Carlo over throws x methods x parameters -> CSV table (--jobs, --shard, merge)",
                   run_sweep)
