// One catch plan and one RETRO adjustment (see retro_tools/catch_adjust.hpp).
#include "retro_tools/catch_adjust.hpp"

#include <cmath>
#include <memory>

#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace retro::tools {
namespace {

constexpr int kT = kDefaultCatchHorizon;
using Planner = control::DdpCatchPlanner<double, kT>;

std::string check(const std::vector<double>& v, std::size_t n, const char* name, bool optional) {
  if (optional && v.empty()) return "";
  if (v.size() != n) return std::string(name) + " needs " + std::to_string(n) + " numbers, got " + std::to_string(v.size());
  for (double x : v)
    if (!std::isfinite(x)) return std::string(name) + " contains a non-finite number";
  return "";
}

nlohmann::json tcp_path(const model::ArmModel<double>& arm, model::ArmData<double>& data, const Planner::PlanT& plan) {
  nlohmann::json path = nlohmann::json::array();
  for (const auto& x : plan.x) {
    const model::JointVec<double> q = x.head<7>();
    (void)model::forward_kinematics(arm, data, q);
    path.push_back({data.tcp_position.x(), data.tcp_position.y(), data.tcp_position.z()});
  }
  return path;
}

nlohmann::json controls(const Planner::PlanT& plan) {
  nlohmann::json c = nlohmann::json::array();
  for (const auto& u : plan.u) c.push_back(std::vector<double>(u.data(), u.data() + u.size()));
  return c;
}

void fill_belief(belief::BeliefTrajectory<double, kT>& b, const std::vector<double>& mean, double sigma, double dt) {
  b.t0_s = 0;
  b.dt_s = dt;
  for (auto& s : b.steps) {
    s.mean = Vec3<double>(mean[0], mean[1], mean[2]);
    s.covariance = Mat3<double>::Identity() * (sigma * sigma);
  }
}

}  // namespace

int plan_and_adjust(const CatchConfig& cfg, const CatchAdjustRequest& r, nlohmann::json& out, std::string& error) {
  out = nlohmann::json::object();
  error = check(r.target, 3, "target", false);
  if (error.empty()) error = check(r.shifted_target, 3, "shifted_target", false);
  if (error.empty()) error = check(r.ball_velocity, 3, "ball_velocity", true);
  if (error.empty()) error = check(r.from, 7, "from", true);
  if (error.empty() && !(std::isfinite(r.horizon_s) && r.horizon_s > 0 && r.horizon_s <= 5))
    error = "horizon_s must be in (0, 5] s, got " + std::to_string(r.horizon_s);
  if (error.empty() && !(std::isfinite(r.sigma_m) && r.sigma_m > 0 && std::isfinite(r.shifted_sigma_m) && r.shifted_sigma_m > 0))
    error = "sigma_m and shifted_sigma_m must be finite and > 0";
  if (error.empty() && !(std::isfinite(r.now_s) && r.now_s >= 0 && r.now_s < r.horizon_s))
    error = "now_s must be in [0, horizon_s), got " + std::to_string(r.now_s);
  const auto method = parse_method(r.method);
  if (error.empty() && (!method || (*method != control::Method::retro_paper && *method != control::Method::retro_sensitivity)))
    error = "method: expected retro_sensitivity or retro_paper, got '" + r.method + "'";
  if (!error.empty()) return 1;

  const auto arm = model::make_panda<double>();
  auto data = std::make_unique<model::ArmData<double>>();
  auto planner = std::make_unique<Planner>(arm);
  planner->configure(cfg.planner);
  const double dt = r.horizon_s / kT;
  auto prior = std::make_unique<belief::BeliefTrajectory<double, kT>>();
  auto posterior = std::make_unique<belief::BeliefTrajectory<double, kT>>();
  fill_belief(*prior, r.target, r.sigma_m, dt);
  fill_belief(*posterior, r.shifted_target, r.shifted_sigma_m, dt);
  control::Intercept<double> ic;
  ic.found = true;
  ic.time_s = r.horizon_s;
  ic.point_m = prior->steps[kT].mean;
  if (!r.ball_velocity.empty()) ic.velocity_m_s = Vec3<double>(r.ball_velocity[0], r.ball_velocity[1], r.ball_velocity[2]);
  control::Intercept<double> ic_post = ic;
  ic_post.point_m = posterior->steps[kT].mean;
  model::JointVec<double> q0 = cfg.controller.q_home;
  if (!r.from.empty()) q0 = Eigen::Map<const model::JointVec<double>>(r.from.data());

  control::PlannerStatus ps = planner->begin(q0, model::JointVec<double>::Zero(), 0.0, *prior, ic, control::SolveKind::cold);
  for (int i = 0; i < 100 && ps == control::PlannerStatus::in_progress; ++i) ps = planner->iterate(10);
  auto plan = std::make_unique<Planner::PlanT>();
  const bool have_plan = ps == control::PlannerStatus::ready && planner->export_plan(*plan);
  out["plan_status"] = have_plan ? "ready" : control::to_string(ps);
  out["steps"] = kT;
  out["dt_s"] = dt;
  if (!have_plan) return 2;
  out["tcp_path"] = tcp_path(arm, *data, *plan);
  out["tcp_final"] = out["tcp_path"].back();
  out["controls"] = controls(*plan);
  const control::PlannerStatus as = planner->adjust(*method, *posterior, ic_post, r.now_s, *plan);
  out["adjust_status"] = adjust::to_string(planner->last_adjust_status());
  out["step"] = planner->last_adjust_step();
  out["tcp_path_adjusted"] = tcp_path(arm, *data, *plan);
  out["tcp_final_adjusted"] = out["tcp_path_adjusted"].back();
  out["controls_adjusted"] = controls(*plan);
  return as == control::PlannerStatus::ready ? 0 : 2;
}

}  // namespace retro::tools
