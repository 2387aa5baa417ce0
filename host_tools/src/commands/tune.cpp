// `retro tune`: derivative-free search (NLopt) over a few weights / RETRO parameters on a fixed, seeded
// throw set, maximising  score = caught fraction - regret_weight * mean regret - compute_weight * mean
// compute ms per throw, and writing the best configuration as YAML (loadable with --config).
//
//   retro tune --throws 10 --params kl_threshold,velocity_weight --evaluations 30 -o out/tuned.yaml
//   retro sim --random 10 --config out/tuned.yaml
//
// The throws are those of `retro sim --random N --seed S`; regret needs one oracle run per throw and
// evaluation (skipped with --regret-weight 0). The default compute weight is 0 because the compute time
// is measured wall-clock time: with a non-zero weight the search path depends on the machine's load.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "retro_tools/batch_run.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/atomic_file.hpp"
#include "retro_tools/command.hpp"
#include "retro_tools/progress.hpp"

#if RETRO_HAVE_NLOPT
#include <nlopt.h>
#endif

namespace {

using retro::tools::CatchConfig;

struct Tunable {
  const char* name;
  const char* key;  // the YAML path in the config
  double lo, hi;    // search box
  bool log_scale;
  double (*get)(const CatchConfig&);
};

const Tunable kTunables[] = {
    {"kl_threshold", "controller.kl_threshold", 0.02, 5.0, true,
     [](const CatchConfig& c) { return c.controller.kl_threshold; }},
    {"eta", "planner.retro_paper.eta", 0.05, 20.0, true,
     [](const CatchConfig& c) { return c.planner.paper.eta; }},
    {"position_weight", "planner.weights.position", 2e3, 1e5, true,
     [](const CatchConfig& c) { return c.planner.weights.position; }},
    {"velocity_weight", "planner.weights.velocity", 1.0, 200.0, true,
     [](const CatchConfig& c) { return c.planner.weights.velocity; }},
    {"acceleration_weight", "planner.weights.acceleration", 2e-4, 2e-2, true,
     [](const CatchConfig& c) { return c.planner.weights.acceleration; }},
    {"hand_velocity_fraction", "planner.hand_velocity_fraction", 0.0, 0.8, false,
     [](const CatchConfig& c) { return c.planner.hand_velocity_fraction; }},
};

// Rounded to 12 significant digits: the starting point is then exactly the base config's value (the log
// map does not round-trip to the last bit) and the written YAML stays readable.
double to_value(const Tunable& t, double u) {
  u = std::clamp(u, 0.0, 1.0);
  const double v = t.log_scale ? t.lo * std::pow(t.hi / t.lo, u) : t.lo + u * (t.hi - t.lo);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return std::strtod(buf, nullptr);
}
double to_unit(const Tunable& t, double v) {
  const double u = t.log_scale ? std::log(std::max(v, 1e-300) / t.lo) / std::log(t.hi / t.lo) : (v - t.lo) / (t.hi - t.lo);
  return std::clamp(u, 0.0, 1.0);
}

struct Evaluation {
  std::vector<double> values;
  int caught = 0, throws = 0;
  double mean_regret = 0, mean_compute_ms = 0, score = -1e300;
};

struct Search {
  CatchConfig base;
  std::vector<const Tunable*> params;
  std::vector<retro::sim::BallThrow> throw_list;
  std::uint64_t seed = 0;
  retro::control::Method method{};
  double regret_weight = 0, compute_weight = 0;
  unsigned jobs = 1;
  bool json = false;
  retro::tools::ProgressLine* progress = nullptr;  // evaluations done of the budget
  std::vector<Evaluation> history;
  Evaluation best;
  std::string error;  // set when an evaluation could not run; the search stops

  // The configuration at the given parameter values (through the config parser: range checks).
  std::string config_at(const std::vector<double>& values, CatchConfig& cfg) const {
    cfg = base;
    for (std::size_t i = 0; i < params.size(); ++i) {
      const std::string err = retro::tools::set_config_number(std::string("--params ") + params[i]->name,
                                                              params[i]->key, values[i], cfg);
      if (!err.empty()) return err;
    }
    return "";
  }

  double evaluate(const double* u) {
    Evaluation e;
    for (std::size_t i = 0; i < params.size(); ++i) e.values.push_back(to_value(*params[i], u[i]));
    CatchConfig cfg;
    error = config_at(e.values, cfg);
    if (!error.empty()) return -1e300;
    const bool with_oracle = regret_weight > 0 && method != retro::control::Method::oracle;
    std::vector<retro::tools::BatchJob> batch;
    for (std::size_t t = 0; t < throw_list.size(); ++t) {
      const std::string name = "random#" + std::to_string(t);
      batch.push_back({&cfg, throw_list[t], seed + t, method, name});
      if (with_oracle) batch.push_back({&cfg, throw_list[t], seed + t, retro::control::Method::oracle, name});
    }
    std::vector<retro::tools::ThrowSummary> out;
    error = retro::tools::run_batch(batch, jobs, out);
    if (!error.empty()) return -1e300;
    const std::size_t step = with_oracle ? 2 : 1;
    double regret_sum = 0, compute_sum = 0;
    for (std::size_t k = 0; k < out.size(); k += step) {
      const auto& s = out[k];
      e.caught += s.caught ? 1 : 0;
      e.throws += 1;
      compute_sum += s.compute_ms_total;
      if (with_oracle) regret_sum += s.cost - out[k + 1].cost;
    }
    e.mean_regret = regret_sum / e.throws;
    e.mean_compute_ms = compute_sum / e.throws;
    e.score = static_cast<double>(e.caught) / e.throws - regret_weight * e.mean_regret -
              compute_weight * e.mean_compute_ms;
    if (progress != nullptr) progress->clear();
    print(e, history.size());
    history.push_back(e);
    if (e.score > best.score) best = e;
    if (progress != nullptr) progress->update(history.size());
    return e.score;
  }

  void print(const Evaluation& e, std::size_t index) const {
    if (json) {
      nlohmann::json j;
      j["evaluation"] = index;
      for (std::size_t i = 0; i < params.size(); ++i) j["params"][params[i]->name] = e.values[i];
      j["caught"] = e.caught;
      j["throws"] = e.throws;
      j["mean_regret"] = e.mean_regret;
      j["mean_compute_ms"] = e.mean_compute_ms;
      j["score"] = e.score;
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("eval %3zu:", index);
      for (std::size_t i = 0; i < params.size(); ++i) std::printf(" %s=%.4g", params[i]->name, e.values[i]);
      std::printf("  caught %d/%d, mean regret %.4g, compute %.1f ms/throw, score %.5f\n", e.caught, e.throws,
                  e.mean_regret, e.mean_compute_ms, e.score);
    }
    std::fflush(stdout);
  }
};

#if RETRO_HAVE_NLOPT
double objective(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free algorithms only
  auto* s = static_cast<Search*>(data);
  if (!s->error.empty()) return -1e300;
  return s->evaluate(x);
}
#endif

// The best configuration as YAML: the --config file's YAML (if any) with the tuned keys and the method set.
std::string best_yaml(const Search& s, const std::string& base_text, const std::string& header) {
  YAML::Node root = base_text.empty() ? YAML::Node(YAML::NodeType::Map) : YAML::Load(base_text);
  if (!root.IsMap()) root = YAML::Node(YAML::NodeType::Map);
  root["method"] = retro::control::to_string(s.method);
  for (std::size_t i = 0; i < s.params.size(); ++i) {
    const std::string key = s.params[i]->key;
    const auto dot1 = key.find('.');
    const auto dot2 = key.find('.', dot1 + 1);
    if (dot2 == std::string::npos) {
      root[key.substr(0, dot1)][key.substr(dot1 + 1)] = s.best.values[i];
    } else {
      root[key.substr(0, dot1)][key.substr(dot1 + 1, dot2 - dot1 - 1)][key.substr(dot2 + 1)] = s.best.values[i];
    }
  }
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << root;
  return header + out.c_str() + "\n";
}

// The unit of a config key as the config schema states it ("-" when it has none).
std::string unit_of(const std::string& key) {
  for (const auto& k : retro::tools::describe_catch_config())
    if (k.key == key) return k.unit.empty() ? "-" : k.unit;
  return "-";
}

int run_tune(int argc, char** argv) {
  std::string names;
  for (const auto& t : kTunables) {
    char line[200];
    std::snprintf(line, sizeof line, "\n  %-22s %-30s [%g, %g]%s (%s)", t.name, t.key, t.lo, t.hi,
                  t.log_scale ? " log" : "", unit_of(t.key).c_str());
    names += line;
  }
  CLI::App app{"Derivative-free search (NLopt) over weights / RETRO parameters on a fixed seeded throw set;\n"
               "maximises  caught fraction - regret_weight * mean regret - compute_weight * mean compute ms/throw\n"
               "and writes the best configuration as YAML. Tunable parameters (search box):" +
                   names,
               "retro tune"};
  std::string config_path, output, method_name = "retro_sensitivity", algorithm = "sbplx";
  std::vector<std::string> param_names = {"kl_threshold", "velocity_weight"};
  int throws = 10, evaluations = 30;
  std::uint64_t seed = 0;
  double regret_weight = 1e-4, compute_weight = 0;
  unsigned jobs = 1;
  bool json = false, progress = false;
  app.add_option("--config", config_path, "base YAML config (default: the built-in defaults)")->check(CLI::ExistingFile);
  app.add_option("--method", method_name, "the method to tune (default retro_sensitivity)");
  app.add_option("--params", param_names, "comma-separated parameters to tune (default kl_threshold,velocity_weight)")
      ->delimiter(',');
  app.add_option("--throws", throws, "throws of the fixed set (those of retro sim --random N; default 10)")
      ->check(CLI::Range(1, 100000));
  auto* seed_opt = app.add_option("--seed", seed, "seed of the throw set (default: the config's)");
  app.add_option("--evaluations", evaluations, "objective evaluations (default 30)")->check(CLI::Range(1, 100000));
  app.add_option("--algorithm", algorithm, "NLopt local derivative-free algorithm: sbplx | neldermead | bobyqa | cobyla");
  app.add_option("--regret-weight", regret_weight, "penalty per unit of mean regret (default 1e-4; 0: no oracle runs)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--compute-weight", compute_weight,
                 "penalty per ms of mean compute per throw (default 0: measured time makes the search load-dependent)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--jobs,-j", jobs, "runs in parallel (threads; default 1)")->check(CLI::Range(1u, 256u));
  app.add_option("-o,--output", output, "the best configuration (YAML; written atomically: unique temporary, fsync, rename)")->required();
  app.add_flag("--json", json, "one JSON line per evaluation and for the result");
  app.add_flag("--progress", progress,
               "progress line on stderr (evaluations done of --evaluations, rate, time left) even when stderr is "
               "not a terminal");
  CLI11_PARSE(app, argc, argv);

  Search s;
  s.base = retro::tools::default_catch_config();
  std::string base_text;
  if (!config_path.empty()) {
    const std::string err = retro::tools::load_catch_config(config_path, s.base);
    if (!err.empty()) {
      std::fprintf(stderr, "retro tune: %s\n", err.c_str());
      return 1;
    }
    std::ifstream f(config_path);
    std::stringstream ss;
    ss << f.rdbuf();
    base_text = ss.str();
  }
  const auto m = retro::tools::parse_method(method_name);
  if (!m) {
    std::fprintf(stderr, "retro tune: --method: unknown method '%s'\n", method_name.c_str());
    return 1;
  }
  s.method = *m;
  for (const auto& n : param_names) {
    const Tunable* found = nullptr;
    for (const auto& t : kTunables)
      if (n == t.name) found = &t;
    if (found == nullptr) {
      std::fprintf(stderr, "retro tune: --params: unknown parameter '%s' (see retro tune --help)\n", n.c_str());
      return 1;
    }
    if (std::find(s.params.begin(), s.params.end(), found) != s.params.end()) {
      std::fprintf(stderr, "retro tune: --params: '%s' given twice\n", n.c_str());
      return 1;
    }
    s.params.push_back(found);
  }
  if (s.params.empty()) {
    std::fprintf(stderr, "retro tune: --params: at least one parameter\n");
    return 1;
  }
  s.seed = seed_opt->count() > 0 ? seed : s.base.seed;
  s.throw_list = retro::tools::random_throws(s.base, s.seed, throws);
  s.regret_weight = regret_weight;
  s.compute_weight = compute_weight;
  s.jobs = jobs;
  s.json = json;

#if RETRO_HAVE_NLOPT
  nlopt_algorithm alg = NLOPT_LN_SBPLX;
  if (algorithm == "neldermead") {
    alg = NLOPT_LN_NELDERMEAD;
  } else if (algorithm == "bobyqa") {
    alg = NLOPT_LN_BOBYQA;
  } else if (algorithm == "cobyla") {
    alg = NLOPT_LN_COBYLA;
  } else if (algorithm != "sbplx") {
    std::fprintf(stderr, "retro tune: --algorithm: unknown algorithm '%s' (sbplx, neldermead, bobyqa, cobyla)\n",
                 algorithm.c_str());
    return 1;
  }
  const unsigned d = static_cast<unsigned>(s.params.size());
  std::vector<double> x(d);
  for (unsigned i = 0; i < d; ++i) x[i] = to_unit(*s.params[i], s.params[i]->get(s.base));
  nlopt_srand(s.seed);
  nlopt_opt opt = nlopt_create(alg, d);
  if (opt == nullptr) {
    std::fprintf(stderr, "retro tune: NLopt: cannot create the optimiser\n");
    return 2;
  }
  nlopt_set_lower_bounds1(opt, 0.0);
  nlopt_set_upper_bounds1(opt, 1.0);
  nlopt_set_max_objective(opt, objective, &s);
  nlopt_set_maxeval(opt, evaluations);
  nlopt_set_initial_step1(opt, 0.2);
  nlopt_set_xtol_abs1(opt, 1e-4);
  double fmax = 0;
  retro::tools::ProgressLine line("retro tune", "evaluations", static_cast<std::uint64_t>(evaluations), progress);
  s.progress = &line;
  const nlopt_result res = nlopt_optimize(opt, x.data(), &fmax);
  nlopt_destroy(opt);
  line.finish(s.history.size());
  s.progress = nullptr;
  if (!s.error.empty()) {
    std::fprintf(stderr, "retro tune: %s\n", s.error.c_str());
    return s.error.rfind("--params", 0) == 0 ? 1 : 2;
  }
  if (res < 0 && s.history.empty()) {
    std::fprintf(stderr, "retro tune: NLopt failed (result %d)\n", static_cast<int>(res));
    return 2;
  }
#else
  (void)algorithm;
  (void)evaluations;
  std::fprintf(stderr, "retro tune: this build has no NLopt (install libnlopt-dev and configure again)\n");
  return 2;
#endif

  std::ostringstream header;
  header << "# retro tune: best of " << s.history.size() << " evaluations (" << retro::control::to_string(s.method)
         << ", " << throws << " throws of retro sim --random " << throws << " --seed " << s.seed << "):\n"
         << "#   caught " << s.best.caught << "/" << s.best.throws << ", mean regret " << s.best.mean_regret
         << ", mean compute " << s.best.mean_compute_ms << " ms/throw, score " << s.best.score << "\n"
         << "#   score = caught fraction - " << regret_weight << " * mean regret - " << compute_weight
         << " * mean compute ms\n";
  const std::string text = best_yaml(s, base_text, header.str());
  {
    CatchConfig check = retro::tools::default_catch_config();
    const std::string err = retro::tools::parse_catch_config(text, output, check);
    if (!err.empty()) {
      std::fprintf(stderr, "retro tune: the written config does not load: %s\n", err.c_str());
      return 2;
    }
  }
  if (const std::string err = retro::tools::write_file_atomically(output, text); !err.empty()) {
    std::fprintf(stderr, "retro tune: -o: %s\n", err.c_str());
    return 1;
  }
  if (json) {
    nlohmann::json j;
    j["best"] = true;
    for (std::size_t i = 0; i < s.params.size(); ++i) j["params"][s.params[i]->name] = s.best.values[i];
    j["caught"] = s.best.caught;
    j["throws"] = s.best.throws;
    j["mean_regret"] = s.best.mean_regret;
    j["mean_compute_ms"] = s.best.mean_compute_ms;
    j["score"] = s.best.score;
    j["evaluations"] = s.history.size();
    j["output"] = output;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("best of %zu evaluations:", s.history.size());
    for (std::size_t i = 0; i < s.params.size(); ++i) std::printf(" %s=%.6g", s.params[i]->name, s.best.values[i]);
    std::printf("  caught %d/%d, mean regret %.4g, score %.5f\nwrote %s\n", s.best.caught, s.best.throws,
                s.best.mean_regret, s.best.score, output.c_str());
  }
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(tune, "Derivative-free search (NLopt) of weights / RETRO parameters -> best YAML config", run_tune)
