// The throws of one `retro sim` invocation (see retro_tools/catch_jobs.hpp).
#include "retro_tools/catch_jobs.hpp"

#include "retro/sim/scenario.hpp"
#include "retro_tools/batch_run.hpp"

namespace retro::tools {

std::string catch_jobs(const std::string& scenario_path, int random, std::optional<std::uint64_t> seed,
                       CatchConfig& cfg, std::vector<CatchJob>& jobs) {
  std::vector<CatchJob> out;
  if (!scenario_path.empty() && random > 0) return "--scenario and --random exclude each other";
  if (!scenario_path.empty()) {
    sim::Scenario sc;
    const std::string err = sim::load_scenario(scenario_path, sc);
    if (!err.empty()) return err;
    cfg.sim = sc.apply(cfg.sim);
    cfg.duration_s = sc.duration_s;
    if (seed) sc.seed = *seed;
    for (std::size_t i = 0; i < sc.throws.size(); ++i)
      out.push_back({sc.throws.size() > 1 ? sc.name + "#" + std::to_string(i) : sc.name, sc.throws[i], sc.run_seed(i)});
  } else if (random > 0) {
    const std::uint64_t base = seed.value_or(cfg.seed);
    const std::vector<sim::BallThrow> throws = random_throws(cfg, base, random);
    for (std::size_t i = 0; i < throws.size(); ++i)
      out.push_back({"random#" + std::to_string(i), throws[i], base + i});
  } else {
    out.push_back({"default", cfg.default_throw, seed.value_or(cfg.seed)});
  }
  jobs = std::move(out);
  return "";
}

}  // namespace retro::tools
