// `retro plan`: one DDP solve from the home pose (or --from) to a target, printed as one JSON object.
//
//   retro plan --form paper|torque --target x,y,z --horizon-s S [--from q1,..,q7] [--warm-from x,y,z]
//              [--steps 25|50|100|200]
// dt = horizon / steps. --warm-from first solves for that target, then re-solves for --target from
// the previous plan (the receding-horizon warm start); `iterations` and `solve_us` are the second solve's.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "retro/ddp/panda_paper_problem.hpp"
#include "retro/ddp/panda_torque_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/panda.hpp"
#include "retro_tools/command.hpp"

namespace {
using namespace retro;
using namespace retro::ddp;

struct PlanArgs {
  std::string form = "paper";
  std::vector<double> target;
  double horizon_s = 0;
  std::vector<double> from;
  std::vector<double> warm_from;
  int steps = 50;
};

bool check_vector(const std::vector<double>& v, std::size_t n, const char* name) {
  if (v.size() != n) {
    std::fprintf(stderr, "retro plan: %s needs %zu comma-separated numbers, got %zu\n", name, n, v.size());
    return false;
  }
  for (double x : v)
    if (!std::isfinite(x)) {
      std::fprintf(stderr, "retro plan: %s contains a non-finite number\n", name);
      return false;
    }
  return true;
}

template <typename P, int T>
int run_plan(const PlanArgs& a) {
  auto p = std::make_unique<P>();
  p->model = model::make_panda<double>();
  p->dt = a.horizon_s / T;
  model::JointVec<double> q0 = model::panda_home<double>();
  if (!a.from.empty())
    for (int i = 0; i < 7; ++i) q0(i) = a.from[static_cast<std::size_t>(i)];
  auto solver = std::make_unique<Solver<P, T>>();
  ControlOf<P> u0 = ControlOf<P>::Zero();
  StateOf<P> x0;
  auto set_target = [&](const std::vector<double>& t) {
    p->cost.target = Vec3<double>(t[0], t[1], t[2]);
    if constexpr (P::NX == 14) {
      x0 = P::initial_state(q0, model::JointVec<double>::Zero());
    } else {
      x0 = p->initial_state(solver->workspace.data, q0);
    }
  };
  if constexpr (P::NX == 14) {
    model::ArmData<double> data;
    (void)model::gravity_torque(p->model, data, q0, u0);
    p->cost.q_ref = q0;
    p->cost.u_ref = u0;
  }
  cold_start(solver->solution, u0);
  nlohmann::json out;
  if (!a.warm_from.empty()) {
    set_target(a.warm_from);
    const SolverStatus ws = solver->solve(*p, x0);
    out["warm_from_status"] = to_string(ws);
    out["warm_from_iterations"] = solver->solution.iterations;
  }
  set_target(a.target);
  const auto t0 = std::chrono::steady_clock::now();
  const SolverStatus st = solver->solve(*p, x0);
  const auto t1 = std::chrono::steady_clock::now();
  const auto& sol = solver->solution;
  typename P::Data d;
  const model::JointVec<double> qT = sol.x_bar[T].template head<7>();
  (void)model::forward_kinematics(p->model, d.arm, qT);
  out["form"] = a.form;
  out["status"] = to_string(st);
  out["iterations"] = sol.iterations;
  out["cost"] = sol.cost;
  out["tcp_error_m"] = (d.arm.tcp_position - p->cost.target).norm();
  out["solve_us"] = std::chrono::duration<double, std::micro>(t1 - t0).count();
  out["steps"] = T;
  out["dt_s"] = p->dt;
  out["horizon_s"] = a.horizon_s;
  out["target"] = a.target;
  out["tcp_final"] = {d.arm.tcp_position.x(), d.arm.tcp_position.y(), d.arm.tcp_position.z()};
  out["control_unit"] = P::NX == 14 ? "N m" : "rad/s";
  nlohmann::json controls = nlohmann::json::array();
  for (const auto& u : sol.u_bar) controls.push_back(std::vector<double>(u.data(), u.data() + 7));
  out["controls"] = controls;
  std::printf("%s\n", out.dump().c_str());
  return has_plan(st) ? 0 : 2;
}

template <typename P>
int dispatch_steps(const PlanArgs& a) {
  switch (a.steps) {
    case 25: return run_plan<P, 25>(a);
    case 50: return run_plan<P, 50>(a);
    case 100: return run_plan<P, 100>(a);
    case 200: return run_plan<P, 200>(a);
    default: break;
  }
  std::fprintf(stderr, "retro plan: --steps must be 25, 50, 100 or 200, got %d\n", a.steps);
  return 1;
}

int run(int argc, char** argv) {
  CLI::App app{"Plan one DDP trajectory to a target and print it as JSON", "retro plan"};
  PlanArgs a;
  app.add_option("--form", a.form, "paper (joint-velocity controls) or torque")->required();
  app.add_option("--target", a.target, "target TCP position x,y,z (m, base frame)")->required()->delimiter(',');
  app.add_option("--horizon-s", a.horizon_s, "horizon (s); dt = horizon / steps")->required();
  app.add_option("--from", a.from, "start configuration q1,..,q7 (rad; default: home)")->delimiter(',');
  app.add_option("--warm-from", a.warm_from, "solve for this target first, then warm-start")->delimiter(',');
  app.add_option("--steps", a.steps, "horizon steps T: 25, 50, 100 or 200 (default 50)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 1;
  }
  if (a.form != "paper" && a.form != "torque") {
    std::fprintf(stderr, "retro plan: --form must be 'paper' or 'torque', got '%s'\n", a.form.c_str());
    return 1;
  }
  if (!check_vector(a.target, 3, "--target")) return 1;
  if (!a.from.empty() && !check_vector(a.from, 7, "--from")) return 1;
  if (!a.warm_from.empty() && !check_vector(a.warm_from, 3, "--warm-from")) return 1;
  if (!(std::isfinite(a.horizon_s) && a.horizon_s > 0.0 && a.horizon_s <= 10.0)) {
    std::fprintf(stderr, "retro plan: --horizon-s must be in (0, 10] s, got %g\n", a.horizon_s);
    return 1;
  }
  if (a.form == "paper") return dispatch_steps<PandaPaperProblem<double>>(a);
  return dispatch_steps<PandaTorqueProblem<double>>(a);
}
}  // namespace

RETRO_TOOL_COMMAND(plan, "Plan one DDP trajectory (paper or torque form) and print it as JSON", run)
