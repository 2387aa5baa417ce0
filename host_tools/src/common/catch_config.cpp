// The catch configuration and its YAML schema (see retro_tools/catch_config.hpp).
#include "retro_tools/catch_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace retro::tools {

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

}  // namespace retro::tools
