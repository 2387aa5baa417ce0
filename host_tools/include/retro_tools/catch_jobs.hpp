#pragma once
// The throws of one `retro sim` invocation (and of the Python module's run_catch): every throw of a
// scenario file, N randomized throws, or the config's default throw, each with its name and run seed.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "retro/sim/ball_throw.hpp"
#include "retro_tools/catch_config.hpp"

namespace retro::tools {

struct CatchJob {
  std::string name;           // the scenario's name ("<name>#<i>" when it has several throws), "random#<i>", "default"
  sim::BallThrow ball_throw;
  std::uint64_t seed = 0;     // run seed (sensor noise)
};

// scenario_path non-empty: its throws, with its ball, camera, integrator and duration applied to `cfg`
// (seed, when given, replaces the scenario's; throw i runs with seed + i). Else random > 0: the throws of
// random_throws(cfg, seed or cfg.seed, random), run seed + i. Else the config's default throw with seed or
// cfg.seed. Empty on success, else the scenario loader's "<file>:<line>:<column>: <field>: <problem>" or
// "--scenario and --random exclude each other"; `jobs` is only assigned on success.
[[nodiscard]] std::string catch_jobs(const std::string& scenario_path, int random, std::optional<std::uint64_t> seed,
                                     CatchConfig& cfg, std::vector<CatchJob>& jobs);

}  // namespace retro::tools
