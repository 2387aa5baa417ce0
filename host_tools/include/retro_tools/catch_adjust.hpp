#pragma once
// One catch plan and one RETRO adjustment of it, outside a run: the planner the controller uses
// (control::DdpCatchPlanner, T = kDefaultCatchHorizon, the config's planner settings) plans from
// `from` (home by default, at rest) to a prior belief of the intercept point, then adjusts the plan in
// closed form for a posterior belief whose mean moved (the Python module's adjust()).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "retro_tools/catch_config.hpp"

namespace retro::tools {

struct CatchAdjustRequest {
  std::vector<double> target;          // prior mean of the intercept point, m (base frame)
  std::vector<double> shifted_target;  // posterior mean, m
  std::vector<double> ball_velocity;   // ball velocity at the intercept, m/s (the wanted hand velocity); empty: 0
  std::vector<double> from;            // start configuration, rad; empty: the config's home pose
  double horizon_s = 0.6;              // plan start to intercept, (0, 5] s
  double sigma_m = 0.02;               // prior standard deviation per axis, m (> 0)
  double shifted_sigma_m = 0.01;       // posterior standard deviation per axis, m (> 0)
  double now_s = 0;                    // when the adjustment acts, s after the plan start, [0, horizon_s)
  std::string method = "retro_sensitivity";  // retro_sensitivity or retro_paper
};

// Fills `out`: plan_status, adjust_status (retro::adjust's status name), step (the line search's step),
// tcp_path / tcp_path_adjusted ((T+1) x 3: the TCP along the plan's states before and after),
// tcp_final / tcp_final_adjusted, controls / controls_adjusted (T x 7, rad/s^2), dt_s, steps.
// Returns 0 when both succeeded, 2 when the plan or the adjustment failed (out says which), 1 for bad
// input with `error` naming the argument ("target needs 3 numbers, got 2"; "method: ...").
[[nodiscard]] int plan_and_adjust(const CatchConfig& cfg, const CatchAdjustRequest& request, nlohmann::json& out,
                                  std::string& error);

}  // namespace retro::tools
