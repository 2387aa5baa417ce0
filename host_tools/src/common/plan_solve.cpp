// One DDP solve to a target (see retro_tools/plan_solve.hpp).
#include "retro_tools/plan_solve.hpp"

#include <chrono>
#include <cstdio>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "retro/ddp/panda_paper_problem.hpp"
#include "retro/ddp/panda_torque_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace retro::tools {
namespace {
using namespace retro::ddp;



std::string check_vector(const std::vector<double>& v, std::size_t n, const char* name) {
  if (v.size() != n)
    return std::string(name) + " needs " + std::to_string(n) + " comma-separated numbers, got " + std::to_string(v.size());
  for (double x : v)
    if (!std::isfinite(x)) return std::string(name) + " contains a non-finite number";
  return "";
}

template <typename P, int T>
int run_plan(const PlanRequest& a, nlohmann::json& out) {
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
  // the plan's predicted hand path: the TCP at every knot of x_bar
  nlohmann::json tcp_path = nlohmann::json::array();
  for (const auto& x : sol.x_bar) {
    const model::JointVec<double> qk = x.template head<7>();
    (void)model::forward_kinematics(p->model, d.arm, qk);
    tcp_path.push_back({d.arm.tcp_position.x(), d.arm.tcp_position.y(), d.arm.tcp_position.z()});
  }
  out["tcp_path"] = tcp_path;
  return has_plan(st) ? 0 : 2;
}

template <typename P>
int dispatch_steps(const PlanRequest& a, nlohmann::json& out, std::string& error) {
  switch (a.steps) {
    case 25: return run_plan<P, 25>(a, out);
    case 50: return run_plan<P, 50>(a, out);
    case 100: return run_plan<P, 100>(a, out);
    case 200: return run_plan<P, 200>(a, out);
    default: break;
  }
  error = "--steps must be 25, 50, 100 or 200, got " + std::to_string(a.steps);
  return 1;
}

}  // namespace

int solve_plan(const PlanRequest& a, nlohmann::json& out, std::string& error) {
  out = nlohmann::json::object();
  error.clear();
  if (a.form != "paper" && a.form != "torque") {
    error = "--form must be 'paper' or 'torque', got '" + a.form + "'";
    return 1;
  }
  error = check_vector(a.target, 3, "--target");
  if (error.empty() && !a.from.empty()) error = check_vector(a.from, 7, "--from");
  if (error.empty() && !a.warm_from.empty()) error = check_vector(a.warm_from, 3, "--warm-from");
  if (!error.empty()) return 1;
  if (!(std::isfinite(a.horizon_s) && a.horizon_s > 0.0 && a.horizon_s <= 10.0)) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "--horizon-s must be in (0, 10] s, got %g", a.horizon_s);
    error = buf;
    return 1;
  }
  if (a.form == "paper") return dispatch_steps<PandaPaperProblem<double>>(a, out, error);
  return dispatch_steps<PandaTorqueProblem<double>>(a, out, error);
}

}  // namespace retro::tools
