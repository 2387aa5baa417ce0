#pragma once
// The catch configuration: every setting of one simulated catch, its built-in defaults (what
// host_tools/configs/default.yaml documents) and the YAML schema that reads it, with
// "<file>:<line>:<column>: <field>: <problem>" messages.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/sim/ball_throw.hpp"
#include "retro/sim/lockstep_runner.hpp"

namespace retro::tools {

// The DDP knots T of the catch plan. T sizes the planner's and the controller's fixed-size storage (a
// template parameter of DdpCatchPlanner and CatchingController), so run_catch is built once per
// supported T and picks one per run from planner.horizon_steps. Each T adds one instantiation of the
// planner, controller and run loop to catch_sim.cpp (compile time), hence a short list.
inline constexpr int kDefaultCatchHorizon = 50;  // the firmware's and every run's T unless configured
inline constexpr int kCatchHorizons[] = {25, 50, 100};
[[nodiscard]] constexpr bool is_catch_horizon(int t) noexcept {
  for (const int h : kCatchHorizons)
    if (h == t) return true;
  return false;
}
// "25, 50, 100" (for messages and --help).
[[nodiscard]] std::string catch_horizons_text();

struct CatchConfig {
  control::ControllerSettings<double> controller{};
  control::InterceptSettings<double> intercept{};
  control::PlannerSettings<double> planner{};
  belief::BallTrackerModel<double> tracker{};
  sim::SimConfig sim{};
  sim::BallThrow default_throw = default_catch_throw();
  int horizon_steps = kDefaultCatchHorizon;  // planner.horizon_steps: the plan's T (one of kCatchHorizons)
  double duration_s = 2.5;  // s of simulated time per throw
  std::uint64_t seed = 1;   // run seed (sensor noise) of the default throw

  // The built-in throw of `retro sim` without a scenario: released at t = 0.1 s from (3, 0.1, 1.3) m,
  // aimed (without drag) at (0.5, 0, 0.55) m in 0.9 s.
  static sim::BallThrow default_catch_throw();
};

// The built-in defaults (what default.yaml documents).
[[nodiscard]] CatchConfig default_catch_config();

// Parse YAML text over `out` (fields not given keep their value). Empty on success, else
// "<source>:<line>:<column>: <field>: <problem>".
[[nodiscard]] std::string parse_catch_config(const std::string& text, const std::string& source, CatchConfig& out);
[[nodiscard]] std::string load_catch_config(const std::string& path, CatchConfig& out);

// One key of the config schema as the reader itself describes it: `retro reference config` prints these,
// so the reference page and the reader cannot disagree.
struct ConfigKeyInfo {
  std::string key;    // dotted path, e.g. "controller.kl_threshold"
  std::string type;   // number, integer, boolean, string, "<N> numbers"
  std::string unit;   // "" when dimensionless or a count
  std::string range;  // accepted values: "[lo, hi]", "(lo, hi]", a list of choices, "any", "finite"
  std::string value;  // the default (the built-in value)
  std::string what;   // what the key sets
};

// Every key of the schema in reading order, with the built-in defaults. Never fails.
[[nodiscard]] std::vector<ConfigKeyInfo> describe_catch_config();

[[nodiscard]] std::optional<control::Method> parse_method(const std::string& name);

}  // namespace retro::tools
