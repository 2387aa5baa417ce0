#pragma once
// One DDP solve from the home pose (or `from`) to a TCP target: `retro plan` and the Python module's
// plan(). dt = horizon_s / steps. warm_from first solves for that target, then re-solves for `target`
// from the previous plan (the receding-horizon warm start); iterations and solve_us are the second solve's.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace retro::tools {

struct PlanRequest {
  std::string form = "paper";    // "paper" (joint-velocity controls) or "torque"
  std::vector<double> target;    // TCP x, y, z (m, base frame)
  double horizon_s = 0;          // (0, 10] s
  std::vector<double> from;      // q1..q7 (rad); empty: home
  std::vector<double> warm_from; // x, y, z; empty: a cold start
  int steps = 50;                // T: 25, 50, 100 or 200
};

// Fills `out` with the JSON object `retro plan` prints (form, status, iterations, cost, tcp_error_m,
// solve_us, steps, dt_s, horizon_s, target, tcp_final, control_unit, controls (T x 7), tcp_path ((T+1) x 3:
// the TCP along the plan's states)) and returns 0 when the solver has a plan, 2 when it ran but has none
// (out still filled). Bad input: returns 1 with `error` naming the argument ("--target needs 3
// comma-separated numbers, got 2") and `out` empty; nothing is solved.
[[nodiscard]] int solve_plan(const PlanRequest& request, nlohmann::json& out, std::string& error);

}  // namespace retro::tools
