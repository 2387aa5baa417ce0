// One simulated catch on the plant (see retro_tools/catch_sim.hpp).
#include "retro_tools/catch_sim.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <utility>

#include "retro/hal/controller_task.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"
#if defined(RETRO_SIM_DRIVES_HAVE_PLANT)
#include "retro/sim/drives/can_lockstep_arm.hpp"
#include "retro/sim/drives/socketcan_lockstep_link.hpp"
#endif

namespace retro::tools {

template <int T>
using Planner = control::DdpCatchPlanner<double, T>;
template <int T>
using Controller = control::CatchingController<Planner<T>, model::ArmModel<double>, model::ArmData<double>>;

std::string catch_horizons_text() {
  std::string s;
  for (const int h : kCatchHorizons) s += (s.empty() ? "" : ", ") + std::to_string(h);
  return s;
}

sim::BallThrow CatchConfig::default_catch_throw() { return sim::reference_catch_throw(); }

CatchConfig default_catch_config() { return CatchConfig{}; }

std::optional<control::Method> parse_method(const std::string& name) {
  using control::Method;
  static const std::map<std::string, Method> names = {
      {"oracle", Method::oracle},
      {"multi_run_ddp", Method::multi_run_ddp},
      {"multi-run-ddp", Method::multi_run_ddp},
      {"multi_run", Method::multi_run_ddp},
      {"warm_start_mpc", Method::warm_start_mpc},
      {"warm-start-mpc", Method::warm_start_mpc},
      {"mpc", Method::warm_start_mpc},
      {"retro_paper", Method::retro_paper},
      {"retro-paper", Method::retro_paper},
      {"retro_sensitivity", Method::retro_sensitivity},
      {"retro-sensitivity", Method::retro_sensitivity},
      {"retro", Method::retro_sensitivity},
  };
  const auto it = names.find(name);
  if (it == names.end()) return std::nullopt;
  return it->second;
}

// ---- YAML reading with file:line:column: field messages ------------------------------------------------
namespace {

struct ConfigError {
  std::string message;
};

std::string where(const std::string& source, const YAML::Node& n, const std::string& field) {
  const YAML::Mark m = n.Mark();
  std::ostringstream s;
  s << source << ":" << (m.line + 1) << ":" << (m.column + 1) << ": " << field << ": ";
  return s.str();
}

class Section {
 public:
  Section(const YAML::Node& node, std::string source, std::string path)
      : node_(node), source_(std::move(source)), path_(std::move(path)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      throw ConfigError{where(source_, node_, path_.empty() ? "(top level)" : path_) + "expected a mapping"};
  }
  ~Section() = default;
  // Call once all keys were read: unknown keys are errors (typos must not pass silently).
  void finish() const {
    if (!node_ || node_.IsNull()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!seen_.count(k)) throw ConfigError{where(source_, kv.first, full(k)) + "unknown field"};
    }
  }
  [[nodiscard]] bool has(const std::string& key) const { return node_ && node_.IsMap() && node_[key]; }
  Section sub(const std::string& key) {
    seen_.insert(key);
    return Section(has(key) ? node_[key] : YAML::Node(), source_, full(key));
  }
  void number(const std::string& key, double& v, double lo = -1e300, double hi = 1e300, bool strict_lo = false) {
    seen_.insert(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    double x = 0;
    try {
      x = n.as<double>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key)) + "expected a number"};
    }
    if (!std::isfinite(x) || x < lo || x > hi || (strict_lo && x <= lo)) {
      std::ostringstream s;
      s << "value " << x << " outside " << (strict_lo ? "(" : "[") << lo << ", " << hi << "]";
      throw ConfigError{where(source_, n, full(key)) + s.str()};
    }
    v = x;
  }
  void integer(const std::string& key, int& v, int lo, int hi) {
    seen_.insert(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    long long x = 0;
    try {
      x = n.as<long long>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key)) + "expected an integer"};
    }
    if (x < lo || x > hi) {
      std::ostringstream s;
      s << "value " << x << " outside [" << lo << ", " << hi << "]";
      throw ConfigError{where(source_, n, full(key)) + s.str()};
    }
    v = static_cast<int>(x);
  }
  void unsigned64(const std::string& key, std::uint64_t& v) {
    seen_.insert(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    try {
      v = n.as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key)) + "expected a non-negative integer"};
    }
  }
  void boolean(const std::string& key, bool& v) {
    seen_.insert(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    try {
      v = n.as<bool>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key)) + "expected true or false"};
    }
  }
  void text(const std::string& key, std::string& v) {
    seen_.insert(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    if (!n.IsScalar()) throw ConfigError{where(source_, n, full(key)) + "expected a string"};
    v = n.as<std::string>();
  }
  template <int N>
  void vector(const std::string& key, Eigen::Matrix<double, N, 1>& v) {
    seen_.insert(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    if (!n.IsSequence() || n.size() != static_cast<std::size_t>(N)) {
      std::ostringstream s;
      s << "expected a list of " << N << " numbers";
      throw ConfigError{where(source_, n, full(key)) + s.str()};
    }
    Eigen::Matrix<double, N, 1> x;
    for (int i = 0; i < N; ++i) {
      try {
        x(i) = n[static_cast<std::size_t>(i)].as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError{where(source_, n[static_cast<std::size_t>(i)], full(key)) + "expected a number"};
      }
      if (!std::isfinite(x(i))) throw ConfigError{where(source_, n, full(key)) + "non-finite value"};
    }
    v = x;
  }
  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] YAML::Node node(const std::string& key) const { return has(key) ? node_[key] : node_; }

 private:
  [[nodiscard]] std::string full(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  YAML::Node node_;
  std::string source_;
  std::string path_;
  std::set<std::string> seen_;
};

void read_config(Section& top, CatchConfig& c) {
  std::string method = control::to_string(c.controller.method);
  top.text("method", method);
  if (top.has("method")) {
    const auto m = parse_method(method);
    if (!m)
      throw ConfigError{where(top.source(), top.node("method"), "method") +
                        "unknown method '" + method +
                        "' (oracle, multi_run_ddp, warm_start_mpc, retro_paper, retro_sensitivity)"};
    c.controller.method = *m;
  }
  top.number("duration_s", c.duration_s, 0.1, 60.0);
  top.unsigned64("seed", c.seed);
  {
    auto s = top.sub("controller");
    auto& k = c.controller;
    std::string iface = k.command_interface == control::CommandInterface::torque ? "torque" : "position";
    s.text("command_interface", iface);
    if (iface == "torque") {
      k.command_interface = control::CommandInterface::torque;
    } else if (iface == "position") {
      k.command_interface = control::CommandInterface::position;
    } else {
      throw ConfigError{where(top.source(), s.node("command_interface"), "controller.command_interface") +
                        "expected position or torque"};
    }
    s.number("control_period_s", k.control_period_s, 1e-4, 0.01);
    s.vector<7>("q_home", k.q_home);
    s.integer("min_fused_observations", k.min_fused_observations, 1, 1000);
    s.number("kl_threshold", k.kl_threshold, 0.0, 1e9);
    s.integer("plan_iterations_per_tick", k.plan_iterations_per_tick, 1, 100);
    s.integer("plan_max_ticks", k.plan_max_ticks, 1, 10000);
    s.integer("warm_iterations", k.warm_iterations, 1, 100);
    s.boolean("retro_relinearise", k.retro_relinearise);
    s.number("min_horizon_s", k.min_horizon_s, 0.0, 10.0);
    s.number("catch_window_s", k.catch_window_s, 0.0, 10.0);
    s.number("retreat_duration_s", k.retreat_duration_s, 0.0, 60.0, true);
    s.number("give_up_after_s", k.give_up_after_s, 0.0, 60.0);
    s.number("joint_stale_s", k.joint_stale_s, 0.0, 1.0);
    s.number("ball_stale_s", k.ball_stale_s, 0.0, 10.0);
    s.number("joint_jump_rad", k.joint_jump_rad, 0.0, 10.0);
    s.number("max_joint_speed_rad_s", k.max_joint_speed_rad_s, 0.0, 100.0);
    s.number("reference_bandwidth_rad_s", k.reference_bandwidth_rad_s, 0.0, 1000.0, true);
    s.number("torque_rate_jerk_share", k.torque_rate_jerk_share, 0.0, 100.0);
    auto tr = s.sub("tracking");
    tr.vector<7>("kp", k.tracking.kp);
    tr.vector<7>("kd", k.tracking.kd);
    tr.boolean("friction_compensation", k.tracking.friction_compensation);
    tr.finish();
    auto rf = s.sub("reflexes");  // control/reflexes.hpp; 0 turns a reflex off
    rf.number("position_margin_rad", k.reflexes.position_margin_rad, -1.0, 1.0);
    rf.number("velocity_limit_fraction", k.reflexes.velocity_limit_fraction, 0.0, 10.0);
    rf.number("torque_limit_fraction", k.reflexes.torque_limit_fraction, 0.0, 10.0);
    rf.number("tracking_error_rad", k.reflexes.tracking_error_rad, 0.0, 10.0);
    rf.number("tcp_speed_mps", k.reflexes.tcp_speed_mps, 0.0, 100.0);
    rf.number("elbow_speed_mps", k.reflexes.elbow_speed_mps, 0.0, 100.0);
    rf.vector<7>("collision_torque_nm", k.reflexes.collision_torque_nm);
    rf.number("observer_gain_per_s", k.reflexes.observer_gain_per_s, 0.0, 10000.0, true);
    rf.finish();
    s.finish();
  }
  {
    auto s = top.sub("intercept");
    auto& i = c.intercept;
    s.vector<3>("shoulder_m", i.shoulder_m);
    s.number("r_min_m", i.r_min_m, 0.0, 2.0);
    s.number("r_max_m", i.r_max_m, 0.0, 2.0, true);
    s.number("z_min_m", i.z_min_m, -2.0, 3.0);
    s.number("x_min_m", i.x_min_m, -2.0, 3.0);
    s.vector<3>("rest_point_m", i.rest_point_m);
    s.number("speed_weight_s", i.speed_weight_s, 0.0, 10.0);
    s.number("min_lead_s", i.min_lead_s, 0.0, 10.0);
    s.number("max_lead_s", i.max_lead_s, 0.0, 10.0, true);
    s.number("scan_step_s", i.scan_step_s, 1e-4, 0.1);
    s.finish();
    if (i.r_min_m >= i.r_max_m)
      throw ConfigError{where(top.source(), top.node("intercept"), "intercept.r_min_m") + "must be below r_max_m"};
  }
  {
    auto s = top.sub("planner");
    auto& p = c.planner;
    auto w = s.sub("weights");
    w.number("position", p.weights.position, 0.0, 1e9, true);
    w.number("velocity", p.weights.velocity, 0.0, 1e9);
    w.number("acceleration", p.weights.acceleration, 0.0, 1e9, true);
    w.number("joint_box", p.weights.joint_box, 0.0, 1e12);
    w.number("joint_margin_rad", p.weights.joint_margin_rad, 0.0, 1.0);
    w.number("velocity_box", p.weights.velocity_box, 0.0, 1e12);
    w.number("velocity_fraction", p.weights.velocity_fraction, 0.0, 1.0, true);
    w.number("acceleration_fraction", p.weights.acceleration_fraction, 0.0, 1.0, true);
    w.finish();
    s.number("hand_velocity_fraction", p.hand_velocity_fraction, 0.0, 1.0);
    s.number("hand_speed_max_m_s", p.hand_speed_max_m_s, 0.0, 5.0);
    auto d = s.sub("ddp");
    d.integer("max_iterations", p.ddp.max_iterations, 1, 10000);
    d.number("stop_expected_reduction", p.ddp.stop_expected_reduction, 0.0, 1e6);
    d.integer("line_search_steps", p.ddp.line_search_steps, 1, 60);
    d.number("regularisation_initial", p.ddp.regularisation_initial, 0.0, 1e9);
    d.number("regularisation_max", p.ddp.regularisation_max, 0.0, 1e30, true);
    d.finish();
    auto r = s.sub("retro_paper");
    r.number("eta", p.paper.eta, 0.0, 1e12, true);
    r.number("p_min", p.paper.p_min, 0.0, 1.0, true);
    r.number("step_scale", p.paper.step_scale, -1e6, 1e6);
    std::string metric = p.paper.metric == adjust::ControlMetric::q_uu ? "q_uu" : "cost_hessian";
    r.text("metric", metric);
    if (metric == "q_uu") {
      p.paper.metric = adjust::ControlMetric::q_uu;
    } else if (metric == "cost_hessian") {
      p.paper.metric = adjust::ControlMetric::cost_hessian;
    } else {
      throw ConfigError{where(top.source(), r.node("metric"), "planner.retro_paper.metric") +
                        "expected q_uu or cost_hessian"};
    }
    r.finish();
    auto q = s.sub("retro_sensitivity");
    q.integer("line_search_steps", p.adjust_line_search_steps, 0, 30);
    q.number("stale_below_step", p.stale_below_step, 0.0, 1.0);
    q.finish();
    // Range-checked as an integer first (the generic message), then against the compiled-in list: the
    // planner exists only for those T (see kCatchHorizons).
    s.integer("horizon_steps", c.horizon_steps, 1, 100000);
    if (!is_catch_horizon(c.horizon_steps))
      throw ConfigError{where(top.source(), s.node("horizon_steps"), "planner.horizon_steps") + "unsupported value " +
                        std::to_string(c.horizon_steps) + " (the planner is built for T = " + catch_horizons_text() +
                        ")"};
    s.finish();
  }
  {
    auto s = top.sub("tracker");
    auto& t = c.tracker.settings;
    s.number("measurement_sigma_m", t.measurement_sigma_m, 0.0, 1.0, true);
    s.number("process_noise_m2_s3", t.process_noise_m2_s3, 0.0, 1e6);
    s.number("gate_chi2", t.gate_chi2, 0.0, 1e6, true);
    s.integer("init_observations", t.init_observations, 3, belief::kMaxInitObservations);
    s.number("max_coast_s", t.max_coast_s, 0.0, 10.0, true);
    s.finish();
  }
  {
    auto s = top.sub("camera");
    auto& cam = c.sim.camera;
    s.number("rate_hz", cam.rate_hz, 1.0, 1000.0);
    s.number("latency_s", cam.latency_s, 0.0, 1.0);
    s.number("noise_std_m", cam.noise_std_m, 0.0, 1.0);
    s.number("dropout_probability", cam.dropout_probability, 0.0, 1.0);
    s.number("outlier_probability", cam.outlier_probability, 0.0, 1.0);
    s.finish();
  }
  {
    auto s = top.sub("events");
    auto& e = c.sim.plant.events;
    s.number("catch_radius_m", e.catch_radius_m, 0.0, 1.0, true);
    s.number("catch_max_relative_speed_mps", e.catch_max_relative_speed_mps, 0.0, 100.0, true);
    s.finish();
  }
  {
    auto s = top.sub("throw");
    auto& t = c.default_throw;
    s.number("release_time_s", t.release_time_s, 0.0, 10.0);
    s.vector<3>("position_m", t.position_m);
    s.vector<3>("velocity_mps", t.velocity_mps);
    s.finish();
  }
  top.finish();
}

}  // namespace

std::string parse_catch_config(const std::string& text, const std::string& source, CatchConfig& out) {
  CatchConfig c = out;
  try {
    const YAML::Node root = YAML::Load(text);
    Section top(root, source, "");
    read_config(top, c);
  } catch (const ConfigError& e) {
    return e.message;
  } catch (const YAML::ParserException& e) {
    std::ostringstream s;
    s << source << ":" << (e.mark.line + 1) << ":" << (e.mark.column + 1) << ": " << e.msg;
    return s.str();
  } catch (const YAML::Exception& e) {
    return source + ": " + e.what();
  }
  if (!control::validate_settings(c.controller)) return source + ": controller: settings rejected by validate_settings";
  out = c;
  return "";
}

std::string load_catch_config(const std::string& path, CatchConfig& out) {
  std::ifstream f(path);
  if (!f) return path + ": cannot open the config file";
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_catch_config(ss.str(), path, out);
}

control::Intercept<double> true_intercept(const CatchConfig& cfg, const sim::BallThrow& t) {
  const belief::BallParams<double> ball = sim::belief_ball_params(cfg.sim.plant.ball);
  // the controller starts planning about min_fused + init observations camera frames after release
  const double frames = cfg.tracker.settings.init_observations + cfg.controller.min_fused_observations;
  const double t_plan = t.release_time_s + frames / cfg.sim.camera.rate_hz + cfg.sim.camera.latency_s;
  return control::choose_intercept(cfg.intercept, ball, Vec3<double>(t.position_m), Vec3<double>(t.velocity_mps),
                                   t.release_time_s, t_plan);
}

namespace {

std::int64_t steady_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The world objects of one run (large: keep them on the heap, built once per run before the loop).
template <int T>
struct World {
  model::ArmModel<double> arm = model::make_panda<double>();
  model::ArmData<double> data{};
  std::unique_ptr<Planner<T>> planner;
  std::unique_ptr<Controller<T>> controller;
};

// Wraps the controller task: times it, and records the plant truth for the summary and the trace.
template <int T>
class InstrumentedTask final : public hal::PeriodicTask {
 public:
  InstrumentedTask(hal::ControllerTask<Controller<T>>& inner, Controller<T>& c, sim::LockstepRunner& runner,
                   World<T>& world, const CatchConfig& cfg, std::vector<TraceRow>* trace)
      : inner_(inner), c_(c), runner_(runner), world_(world), cfg_(cfg), trace_(trace) {}

  hal::TickOutcome tick(hal::Nanoseconds now) noexcept override {
    const auto outcome = inner_.tick(now);
    const double us = static_cast<double>(inner_.last_compute_ns()) * 1e-3;
    tick_us_.push_back(us);
    const sim::PlantState& ps = runner_.plant().state();
    const double t = hal::to_seconds(now);
    const auto& out = inner_.last_output();
    // control effort: commanded acceleration from successive commanded velocities
    if (have_prev_) {
      const double dt = cfg_.controller.control_period_s;
      const Eigen::Matrix<double, 7, 1> qdd = (out.qd_cmd - prev_qd_cmd_) / dt;
      if (c_.has_intercept() && t <= c_.intercept().time_s)
        control_cost_ += dt * 0.5 * cfg_.planner.weights.acceleration * qdd.squaredNorm();
    }
    prev_qd_cmd_ = out.qd_cmd;
    have_prev_ = true;
    if (ps.ball_phase == sim::BallPhase::flying) {
      // Closest approach within the coming tick, not only at the tick: at 5 m/s the ball moves 5 mm per
      // tick, and a caught ball leaves the flying phase inside the catch sphere between two ticks. The
      // relative motion is taken as linear over the tick: min over tau in [0, dt] of |d + tau v_rel|.
      Eigen::Matrix<double, 3, 7> J;
      model::tcp_position_jacobian(world_.arm, world_.data, ps.q, J);
      const Eigen::Vector3d d = ps.ball_position_m - ps.tcp_position_m;
      const Eigen::Vector3d v_rel = ps.ball_velocity_mps - J * ps.qd;
      const double vv = v_rel.squaredNorm();
      double tau = vv > 0.0 ? -d.dot(v_rel) / vv : 0.0;
      tau = std::clamp(tau, 0.0, cfg_.controller.control_period_s);
      const double dmin = (d + tau * v_rel).norm();
      if (dmin < miss_) {
        miss_ = dmin;
        rel_speed_ = v_rel.norm();
      }
      last_d_ = d;
      last_v_rel_ = v_rel;
      was_flying_ = true;
    } else if (ps.ball_phase == sim::BallPhase::caught && was_flying_) {
      // Caught at the entry of the catch sphere: report the closest approach the ball's path (linear over
      // at most 20 ms from the last flying tick) makes, so the miss distance measures the aim, not the radius.
      const double vv = last_v_rel_.squaredNorm();
      const double tau = vv > 0.0 ? std::clamp(-last_d_.dot(last_v_rel_) / vv, 0.0, 0.02) : 0.0;
      miss_ = std::min(miss_, (last_d_ + tau * last_v_rel_).norm());
      was_flying_ = false;
    }
    // terminal cost at the controller's intercept time, on the measured state, against the truth
    if (c_.has_intercept() && !terminal_done_ && t >= c_.intercept().time_s) {
      terminal_done_ = true;
      Eigen::Matrix<double, 3, 7> J;
      model::tcp_position_jacobian(world_.arm, world_.data, ps.q, J);
      const Eigen::Vector3d e = world_.data.tcp_position - ps.ball_position_m;
      Eigen::Vector3d v = cfg_.planner.hand_velocity_fraction * ps.ball_velocity_mps;
      if (v.norm() > cfg_.planner.hand_speed_max_m_s) v *= cfg_.planner.hand_speed_max_m_s / v.norm();
      const Eigen::Vector3d ev = J * ps.qd - v;
      terminal_cost_ = 0.5 * cfg_.planner.weights.position * e.squaredNorm() +
                       0.5 * cfg_.planner.weights.velocity * ev.squaredNorm();
    }
    if (trace_ != nullptr) {
      TraceRow r;
      r.t_s = t;
      r.state = static_cast<int>(out.state);
      r.tick_us = us;
      r.q = ps.q;
      r.q_cmd = out.q_cmd;
      r.cmd = out.value;
      r.tcp = ps.tcp_position_m;
      r.ball = ps.ball_position_m;
      r.ball_phase = static_cast<int>(ps.ball_phase);
      r.has_intercept = c_.has_intercept();
      if (r.has_intercept) {
        r.intercept = c_.intercept().point_m;
        r.intercept_t_s = c_.intercept().time_s;
      }
      r.max_kl = c_.last_max_kl();
      trace_->push_back(r);
    }
    return outcome;
  }
  void on_abort() noexcept override { inner_.on_abort(); }

  std::vector<double> tick_us_;
  double miss_ = std::numeric_limits<double>::infinity();
  double rel_speed_ = 0;
  double control_cost_ = 0;
  double terminal_cost_ = 0;
  bool terminal_done_ = false;

 private:
  hal::ControllerTask<Controller<T>>& inner_;
  Controller<T>& c_;
  sim::LockstepRunner& runner_;
  World<T>& world_;
  const CatchConfig& cfg_;
  std::vector<TraceRow>* trace_;
  Eigen::Matrix<double, 7, 1> prev_qd_cmd_ = Eigen::Matrix<double, 7, 1>::Zero();
  bool have_prev_ = false;
  Eigen::Vector3d last_d_ = Eigen::Vector3d::Zero();      // ball - TCP at the last flying tick, m
  Eigen::Vector3d last_v_rel_ = Eigen::Vector3d::Zero();  // ball velocity relative to the TCP there, m/s
  bool was_flying_ = false;
};

}  // namespace

sim::SimConfig catch_sim_config(const CatchConfig& cfg) {
  sim::SimConfig sc = cfg.sim;
  sc.control_period = hal::from_seconds(cfg.controller.control_period_s);
  return sc;
}

namespace {

// run_catch at horizon T; `s` has the scenario and method names.
template <int T>
ThrowSummary run_catch_at(const CatchConfig& cfg, const sim::BallThrow& ball_throw, std::uint64_t seed,
                          control::Method method, std::vector<TraceRow>* trace, const ArmRoute& route,
                          ThrowSummary s) {
  const ArmBackend backend = route.backend;
  World<T> world;
  world.planner = std::make_unique<Planner<T>>(world.arm);
  world.planner->configure(cfg.planner);
  world.controller = std::make_unique<Controller<T>>(*world.planner, world.arm, world.data);
  if (!configure_catch_controller(*world.controller, cfg, method, ball_throw)) {
    s.status = "invalid_settings";
    return s;
  }
  const control::ControllerSettings<double>& cs = world.controller->settings();
  const sim::SimConfig sc = catch_sim_config(cfg);
  auto runner = std::make_unique<sim::LockstepRunner>(sc);
  const std::string err = runner->reset(cfg.controller.q_home, ball_throw, seed);
  if (!err.empty()) {
    s.status = "invalid_argument: " + err;
    return s;
  }
  // The arm: the runner's SimArm, or (over CAN) the CANopen master in front of drives on the same plant.
#if defined(RETRO_SIM_DRIVES_HAVE_PLANT)
  std::unique_ptr<sim::CanLockstepArm> can;
  std::unique_ptr<sim::SocketCanLockstepLink> socket_link;
  const bool torque = cs.command_interface == control::CommandInterface::torque;
  if (backend == ArmBackend::socketcan) {
    socket_link = std::make_unique<sim::SocketCanLockstepLink>();
    sim::SocketCanLinkConfig lc{};
    lc.interface = route.can_interface.c_str();
    lc.fd = route.can_fd;
    const hal::CanStatus cst = socket_link->open(lc);
    if (cst != hal::CanStatus::ok) {
      s.status = "invalid_argument: " + route.can_interface + ": " + hal::to_string(cst);
      return s;
    }
  }
  if (backend != ArmBackend::direct) {
    sim::CanLockstepConfig cc = sim::panda_can_config(
        runner->plant(), torque ? hal::ControlMode::torque : hal::ControlMode::position, sc.control_period);
    cc.master.fd = route.can_fd;
    can = socket_link ? std::make_unique<sim::CanLockstepArm>(*runner, cc, *socket_link)
                      : std::make_unique<sim::CanLockstepArm>(*runner, cc);
    if (can->start() != hal::Status::ok) {
      s.status = "invalid_argument: the CAN master rejected its configuration";
      return s;
    }
  }
  hal::Arm& arm = can ? can->arm() : runner->arm();
#else
  if (backend != ArmBackend::direct) {
    s.status = "invalid_argument: built without the simulated CiA 402 drives (sim_drives)";
    return s;
  }
  hal::Arm& arm = runner->arm();
#endif
  hal::ControllerTask<Controller<T>> task(*world.controller, arm, runner->ball_sensor(), runner->clock(), &steady_ns);
  InstrumentedTask<T> inst(task, *world.controller, *runner, world, cfg, trace);
  if (trace != nullptr) trace->reserve(static_cast<std::size_t>(cfg.duration_s / cfg.controller.control_period_s) + 16);
  inst.tick_us_.reserve(static_cast<std::size_t>(cfg.duration_s / cfg.controller.control_period_s) + 16);
  sim::RunOptions opt;
  opt.duration_s = cfg.duration_s;
  opt.stop_on_catch = false;  // keep running: the controller retreats and finishes
  opt.stop_on_ball_floor = true;
#if defined(RETRO_SIM_DRIVES_HAVE_PLANT)
  const sim::RunResult rr = runner->run(can ? can->task(inst) : static_cast<hal::PeriodicTask&>(inst), opt);
  if (can) {
    const sim::CanLockstepStats& st = can->stats();
    const hal::CanopenMaster& m = can->master();
    CanSummary c;
    c.mode = torque ? "cst" : "csp";
    c.transport = socket_link ? "socketcan:" + route.can_interface : std::string("memory");
    c.fd = route.can_fd;
    c.operation_enabled = st.all_operation_enabled;
    c.enabled_at_s = st.enabled_at >= 0 ? hal::to_seconds(st.enabled_at) : -1.0;
    c.cycles = st.cycles;
    c.frames = st.frames;
    c.payload_bytes = st.payload_bytes;
    c.dropped = st.dropped;
    c.timeouts = st.timeouts;
    c.frames_per_cycle = st.enabled_cycles > 0 ? static_cast<double>(st.enabled_frames) / st.enabled_cycles : 0.0;
    c.bus_load = st.bus_load(sc.control_period, false);
    c.bus_load_worst = st.bus_load(sc.control_period, true);
    c.trips = m.counters().trips;
    c.trip_reason = hal::to_string(m.trip_reason());
    c.limited_commands = m.counters().limited_commands;
    c.rejected_commands = m.counters().rejected_commands;
    c.missed_syncs = m.counters().missed_syncs;
    c.malformed_frames = m.counters().malformed_frames;
    s.can = c;
  }
#else
  const sim::RunResult rr = runner->run(inst, opt);
#endif

  s.caught = rr.caught;
  s.miss_distance_m = std::isfinite(inst.miss_) ? inst.miss_ : -1.0;
  s.relative_speed_mps = inst.rel_speed_;
  const auto& st = world.controller->stats();
  s.adjustments = st.adjustments;
  s.replans = st.replans;
  const control::ReflexPeaks<double>& pk = world.controller->reflex_peaks();
  s.peak_tcp_speed_mps = pk.tcp_speed_mps;
  s.peak_elbow_speed_mps = pk.elbow_speed_mps;
  s.peak_joint_velocity_fraction = pk.velocity_fraction;
  s.peak_joint_torque_fraction = pk.torque_fraction;
  s.peak_tracking_error_rad = pk.tracking_error_rad;
  s.peak_external_torque_nm = pk.external_torque_nm;
  s.intercept_time_s = world.controller->has_intercept() ? world.controller->intercept().time_s : 0.0;
  if (!inst.tick_us_.empty()) {
    std::vector<double> v = inst.tick_us_;
    std::sort(v.begin(), v.end());
    s.tick_us_median = v[v.size() / 2];
    s.tick_us_max = v.back();
    for (double x : v) s.compute_ms_total += x * 1e-3;
  }
  s.control_cost = inst.control_cost_;
  s.cost = inst.control_cost_ + inst.terminal_cost_;
  s.controller_state = control::to_string(world.controller->state());
  if (world.controller->state() == control::ControllerState::safe_stop) {
    s.status = std::string("safe_stop:") + control::to_string(world.controller->fault());
  } else {
    s.status = sim::to_string(rr.status);
  }
  if (!rr.ok()) s.status += ": " + rr.message;
  if (s.can && s.can->trip_reason != "none") s.status += ", trip " + s.can->trip_reason;
  return s;
}

// One instantiation of run_catch_at per entry of kCatchHorizons; the fold stops at the first match.
template <std::size_t... I>
ThrowSummary dispatch_horizon(std::index_sequence<I...>, const CatchConfig& cfg, const sim::BallThrow& ball_throw,
                              std::uint64_t seed, control::Method method, std::vector<TraceRow>* trace,
                              const ArmRoute& route, ThrowSummary s) {
  const bool ran = ((cfg.horizon_steps == kCatchHorizons[I] &&
                     (s = run_catch_at<kCatchHorizons[I]>(cfg, ball_throw, seed, method, trace, route, s),
                      true)) ||
                    ...);
  if (!ran)  // parse_catch_config refuses these; a config built in code may still hold one
    s.status = "invalid_settings: planner.horizon_steps " + std::to_string(cfg.horizon_steps) + " (supported: " +
               catch_horizons_text() + ")";
  return s;
}

}  // namespace

bool within_panda_limits(const ThrowSummary& s) {
  return s.peak_tcp_speed_mps <= kPandaCartesianSpeedLimitMps && s.peak_elbow_speed_mps <= kPandaCartesianSpeedLimitMps &&
         s.peak_joint_velocity_fraction <= 1.0 && s.peak_joint_torque_fraction <= 1.0;
}

ThrowSummary run_catch(const CatchConfig& cfg, const sim::BallThrow& ball_throw, std::uint64_t seed,
                       control::Method method, const std::string& scenario_name, std::vector<TraceRow>* trace,
                       const ArmRoute& route) {
  ThrowSummary s;
  s.scenario = scenario_name;
  s.method = control::to_string(method);
  return dispatch_horizon(std::make_index_sequence<std::size(kCatchHorizons)>{}, cfg, ball_throw, seed, method, trace,
                          route, std::move(s));
}

std::string write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows) {
  return write_trace_csv(path, rows, nullptr);
}

std::string write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows, const TraceMeta* meta) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) return path + ": cannot write the trace";
    const std::vector<std::string> columns = trace_columns(true);
    for (std::size_t i = 0; i < columns.size(); ++i) f << (i == 0 ? "" : ",") << columns[i];
    f << '\n';
    if (meta != nullptr) write_trace_meta(f, *meta);  // trace_csv.cpp: comment lines, columns unchanged
    char buf[64];
    auto num = [&](double x) {
      std::snprintf(buf, sizeof buf, "%.9g", x);
      f << ',' << buf;
    };
    for (const auto& r : rows) {
      std::snprintf(buf, sizeof buf, "%.6f", r.t_s);
      f << buf << ',' << r.state;
      num(r.tick_us);
      for (int i = 0; i < 7; ++i) num(r.q(i));
      for (int i = 0; i < 7; ++i) num(r.q_cmd(i));
      for (int i = 0; i < 3; ++i) num(r.tcp(i));
      for (int i = 0; i < 3; ++i) num(r.ball(i));
      f << ',' << r.ball_phase << ',' << (r.has_intercept ? 1 : 0);
      for (int i = 0; i < 3; ++i) num(r.intercept(i));
      num(r.intercept_t_s);
      num(r.max_kl);
      for (int i = 0; i < 7; ++i) num(r.cmd(i));
      f << '\n';
    }
    if (!f) return path + ": write failed";
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return path + ": cannot rename " + tmp;
  return "";
}

std::string write_trace_plot(const std::string& png_path, const std::vector<TraceRow>& rows,
                             const ThrowSummary& summary) {
  const std::string data = png_path + ".data.tmp";
  const std::string script = png_path + ".gp.tmp";
  const std::string tmp_png = png_path + ".tmp";
  {
    std::ofstream f(data);
    if (!f) return png_path + ": cannot write the plot data";
    // block 0: per tick (t, tcp xyz, ball xyz (flying only, else NaN), q1..q7)
    for (const auto& r : rows) {
      f << r.t_s << ' ' << r.tcp.x() << ' ' << r.tcp.y() << ' ' << r.tcp.z() << ' ';
      if (r.ball_phase == static_cast<int>(sim::BallPhase::flying) ||
          r.ball_phase == static_cast<int>(sim::BallPhase::caught))
        f << r.ball.x() << ' ' << r.ball.y() << ' ' << r.ball.z();
      else
        f << "NaN NaN NaN";
      for (int i = 0; i < 7; ++i) f << ' ' << r.q(i);
      f << ' ' << (r.tcp - r.ball).norm() << '\n';
    }
    f << "\n\n";
    // block 1: the predicted intercept each time it changed (t, x, y, z)
    Eigen::Vector3d last(1e9, 1e9, 1e9);
    for (const auto& r : rows) {
      if (!r.has_intercept || (r.intercept - last).norm() < 1e-6) continue;
      last = r.intercept;
      f << r.t_s << ' ' << r.intercept.x() << ' ' << r.intercept.y() << ' ' << r.intercept.z() << '\n';
    }
    if (!f) return png_path + ": write failed";
  }
  {
    std::ofstream g(script);
    if (!g) return png_path + ": cannot write the gnuplot script";
    char title[256];
    std::snprintf(title, sizeof title, "%s, %s: %s, miss %.1f mm", summary.scenario.c_str(), summary.method.c_str(),
                  summary.caught ? "caught" : "not caught", summary.miss_distance_m * 1e3);
    g << "set terminal pngcairo size 1400,1000 font ',11' noenhanced\n"  // noenhanced: '_' in method names is not a subscript
      << "set output '" << tmp_png << "'\n"
      << "set datafile missing 'NaN'\n"
      << "set multiplot layout 2,2 title '" << title << "'\n"
      << "set grid\nset key top right\n"
      << "set title 'Side view (x-z)'\nset xlabel 'x (m)'\nset ylabel 'z (m)'\nset size ratio -1\n"
      << "plot '" << data << "' index 0 using 5:7 with lines lw 2 title 'ball', "
      << "'' index 0 using 2:4 with lines lw 2 title 'TCP', "
      << "'' index 1 using 2:4 with points pt 7 ps 0.8 title 'predicted intercept'\n"
      << "set title 'Top view (x-y)'\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
      << "plot '" << data << "' index 0 using 5:6 with lines lw 2 title 'ball', "
      << "'' index 0 using 2:3 with lines lw 2 title 'TCP', "
      << "'' index 1 using 2:3 with points pt 7 ps 0.8 title 'predicted intercept'\n"
      << "set size noratio\n"
      << "set title 'Joint trajectories'\nset xlabel 'time (s)'\nset ylabel 'joint angle (rad)'\n"
      << "plot for [i=1:7] '" << data << "' index 0 using 1:(column(7+i)) with lines lw 1.5 title sprintf('q%d', i)\n"
      << "set title 'TCP-to-ball distance and intercept estimate'\nset xlabel 'time (s)'\nset ylabel 'distance (m)'\n"
      << "set logscale y\n"
      << "plot '" << data << "' index 0 using 1:15 with lines lw 2 title '|TCP - ball| (m)'\n"
      << "unset logscale y\nunset multiplot\n";
  }
  const std::string cmd = "gnuplot '" + script + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return png_path + ": cannot run gnuplot";
  std::string output;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) output += buf;
  const int rc = pclose(p);
  std::remove(data.c_str());
  std::remove(script.c_str());
  if (rc != 0) {
    std::remove(tmp_png.c_str());
    return png_path + ": gnuplot failed: " + output;
  }
  if (std::rename(tmp_png.c_str(), png_path.c_str()) != 0) return png_path + ": cannot rename " + tmp_png;
  return "";
}

}  // namespace retro::tools
