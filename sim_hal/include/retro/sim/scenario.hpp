#pragma once
// Scenario files: one throw or a batch, with the seed and the settings that make a run reproducible
// exactly. Human-readable YAML; the format is documented in docs/scenarios.md. Parsing never throws:
// failures come back as a message "<file>:<line>:<column>: <field>: <problem>".
#include <cstdint>
#include <string>
#include <vector>

#include "retro/sim/ball_throw.hpp"
#include "retro/sim/lockstep_runner.hpp"

namespace retro::sim {

inline constexpr const char* kScenarioFormat = "retro-scenario/1";

struct Scenario {
  std::string name = "unnamed";
  std::uint64_t seed = 1;
  double duration_s = 2.5;
  JointVector initial_q = panda_ready_pose();
  BallConfig ball;               // optional section `ball`
  CameraConfig camera;           // optional section `camera`
  IntegratorConfig integrator;   // optional section `integrator` (tolerances, max steps)
  std::vector<BallThrow> throws;  // at least one
  // Seed of throw i's run: seed + i (so that every throw of a batch has its own noise stream).
  [[nodiscard]] std::uint64_t run_seed(std::size_t i) const noexcept { return seed + i; }
  // SimConfig with this scenario's ball, camera, integrator and seed applied over `base`.
  [[nodiscard]] SimConfig apply(const SimConfig& base = {}) const;
};

// Parse YAML text. `source` names the text in messages (a file name). Empty string on success.
[[nodiscard]] std::string parse_scenario(const std::string& text, const std::string& source, Scenario& out);
// Read and parse a file. Empty string on success, else a message naming file, line, field.
[[nodiscard]] std::string load_scenario(const std::string& path, Scenario& out);
// Exact text form (doubles in shortest round-trip notation: load(save(s)) == s bit for bit).
[[nodiscard]] std::string scenario_to_yaml(const Scenario& s);
// Write to <path>.tmp, then rename. Empty string on success.
[[nodiscard]] std::string save_scenario(const std::string& path, const Scenario& s);

// `count` throws drawn from `distribution` with a SimRandom seeded by `seed` (scenario seed = seed too).
[[nodiscard]] Scenario make_random_scenario(const ThrowDistribution& distribution, std::uint64_t seed, int count,
                                            const BallConfig& ball = {});

}  // namespace retro::sim
