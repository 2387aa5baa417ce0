// The catch configuration and its YAML schema (see retro_tools/catch_config.hpp).
#include "retro_tools/catch_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <vector>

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

// A key of the schema: its name, its unit ("" when dimensionless or a count) and what it sets. The
// reader uses the name; describe mode records all three for `retro reference config`.
struct Key {
  std::string name;
  std::string unit;
  std::string what;
};

// Defaults with ten significant digits, so that every shipped default prints as written.
std::string format_number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

// One YAML mapping of the schema. Reading mode (a node): each reader call checks its key's type and range
// and stores the value. Describe mode (a sink, no node): each reader call records the key, its range and
// the value it would keep, the default, so the one schema serves both reading and the reference page.
class Section {
 public:
  Section(const YAML::Node& node, std::string source, std::string path, std::vector<ConfigKeyInfo>* describe = nullptr)
      : node_(node), source_(std::move(source)), path_(std::move(path)), describe_(describe) {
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
    return Section(has(key) ? node_[key] : YAML::Node(), source_, full(key), describe_);
  }
  void number(const Key& key, double& v, double lo = -1e300, double hi = 1e300, bool strict_lo = false) {
    record(key, "number", range_text(lo, hi, strict_lo), format_number(v));
    if (!has(key.name)) return;
    const YAML::Node n = node_[key.name];
    double x = 0;
    try {
      x = n.as<double>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key.name)) + "expected a number"};
    }
    if (!std::isfinite(x) || x < lo || x > hi || (strict_lo && x <= lo)) {
      std::ostringstream s;
      s << "value " << x << " outside " << range_text(lo, hi, strict_lo);
      throw ConfigError{where(source_, n, full(key.name)) + s.str()};
    }
    v = x;
  }
  // `choices`, when given, is what describe mode lists as the range (the caller checks it after reading).
  void integer(const Key& key, int& v, int lo, int hi, const std::string& choices = "") {
    record(key, "integer", choices.empty() ? "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]" : choices,
           std::to_string(v));
    if (!has(key.name)) return;
    const YAML::Node n = node_[key.name];
    long long x = 0;
    try {
      x = n.as<long long>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key.name)) + "expected an integer"};
    }
    if (x < lo || x > hi) {
      std::ostringstream s;
      s << "value " << x << " outside [" << lo << ", " << hi << "]";
      throw ConfigError{where(source_, n, full(key.name)) + s.str()};
    }
    v = static_cast<int>(x);
  }
  void unsigned64(const Key& key, std::uint64_t& v) {
    record(key, "integer", "[0, 2^64 - 1]", std::to_string(v));
    if (!has(key.name)) return;
    const YAML::Node n = node_[key.name];
    try {
      v = n.as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key.name)) + "expected a non-negative integer"};
    }
  }
  void boolean(const Key& key, bool& v) {
    record(key, "boolean", "true, false", v ? "true" : "false");
    if (!has(key.name)) return;
    const YAML::Node n = node_[key.name];
    try {
      v = n.as<bool>();
    } catch (const YAML::Exception&) {
      throw ConfigError{where(source_, n, full(key.name)) + "expected true or false"};
    }
  }
  // `choices`: as for integer().
  void text(const Key& key, std::string& v, const std::string& choices = "") {
    record(key, "string", choices.empty() ? "any" : choices, v);
    if (!has(key.name)) return;
    const YAML::Node n = node_[key.name];
    if (!n.IsScalar()) throw ConfigError{where(source_, n, full(key.name)) + "expected a string"};
    v = n.as<std::string>();
  }
  template <int N>
  void vector(const Key& key, Eigen::Matrix<double, N, 1>& v) {
    if (describe_ != nullptr) {
      std::string d = "[";
      for (int i = 0; i < N; ++i) d += (i == 0 ? "" : ", ") + format_number(v(i));
      record(key, std::to_string(N) + " numbers", "finite", d + "]");
    }
    seen_.insert(key.name);
    if (!has(key.name)) return;
    const YAML::Node n = node_[key.name];
    if (!n.IsSequence() || n.size() != static_cast<std::size_t>(N)) {
      std::ostringstream s;
      s << "expected a list of " << N << " numbers";
      throw ConfigError{where(source_, n, full(key.name)) + s.str()};
    }
    Eigen::Matrix<double, N, 1> x;
    for (int i = 0; i < N; ++i) {
      try {
        x(i) = n[static_cast<std::size_t>(i)].as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError{where(source_, n[static_cast<std::size_t>(i)], full(key.name)) + "expected a number"};
      }
      if (!std::isfinite(x(i))) throw ConfigError{where(source_, n, full(key.name)) + "non-finite value"};
    }
    v = x;
  }
  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] YAML::Node node(const std::string& key) const { return has(key) ? node_[key] : node_; }

 private:
  [[nodiscard]] std::string full(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  // The range as the error message writes it (the stream's default six digits), so the reference page
  // and the messages agree.
  static std::string range_text(double lo, double hi, bool strict_lo) {
    std::ostringstream s;
    s << (strict_lo ? "(" : "[") << lo << ", " << hi << "]";
    return s.str();
  }
  void record(const Key& key, const std::string& type, const std::string& range, const std::string& value) {
    seen_.insert(key.name);
    if (describe_ != nullptr) describe_->push_back({full(key.name), type, key.unit, range, value, key.what});
  }
  YAML::Node node_;
  std::string source_;
  std::string path_;
  std::vector<ConfigKeyInfo>* describe_;
  std::set<std::string> seen_;
};

void read_config(Section& top, CatchConfig& c) {
  std::string method = control::to_string(c.controller.method);
  const std::string methods = "oracle, multi_run_ddp, warm_start_mpc, retro_paper, retro_sensitivity";
  top.text({"method", "", "planning method: oracle plans once toward the true intercept; multi_run_ddp re-solves "
                          "cold and retro_paper, retro_sensitivity adjust in closed form when KL > kl_threshold; "
                          "warm_start_mpc runs warm DDP iterations at every camera frame"},
           method, methods);
  if (top.has("method")) {
    const auto m = parse_method(method);
    if (!m)
      throw ConfigError{where(top.source(), top.node("method"), "method") +
                        "unknown method '" + method +
                        "' (" + methods + ")"};
    c.controller.method = *m;
  }
  top.number({"duration_s", "s", "simulated time per throw"}, c.duration_s, 0.1, 60.0);
  top.unsigned64({"seed", "", "run seed of the default throw (sensor noise, dropped frames, outliers)"}, c.seed);
  {
    auto s = top.sub("controller");
    auto& k = c.controller;
    std::string iface = k.command_interface == control::CommandInterface::torque ? "torque" : "position";
    s.text({"command_interface", "", "torque: computed torque + gravity + friction (the Panda's FCI); position: the drive's position loop"}, iface, "position, torque");
    if (iface == "torque") {
      k.command_interface = control::CommandInterface::torque;
    } else if (iface == "position") {
      k.command_interface = control::CommandInterface::position;
    } else {
      throw ConfigError{where(top.source(), s.node("command_interface"), "controller.command_interface") +
                        "expected position or torque"};
    }
    s.number({"control_period_s", "s", "control tick period"}, k.control_period_s, 1e-4, 0.01);
    s.vector<7>({"q_home", "rad", "start and retreat pose (7 joints)"}, k.q_home);
    s.integer({"min_fused_observations", "frames", "camera frames fused after the track started before the first plan"}, k.min_fused_observations, 1, 1000);
    s.number({"kl_threshold", "nats", "lambda: adjust or re-plan when max_t KL(posterior_t || prior_t) exceeds it"}, k.kl_threshold, 0.0, 1e9);
    s.integer({"plan_iterations_per_tick", "", "DDP iterations per control tick while planning (time slicing)"}, k.plan_iterations_per_tick, 1, 100);
    s.integer({"plan_max_ticks", "ticks", "ticks of planning before the plan starts"}, k.plan_max_ticks, 1, 10000);
    s.integer({"warm_iterations", "", "warm DDP iterations per camera frame (warm_start_mpc) and per warm re-plan"}, k.warm_iterations, 1, 100);
    s.boolean({"retro_relinearise", "", "retro_sensitivity: a warm re-plan after an adjustment whose step was shortened"}, k.retro_relinearise);
    s.number({"min_horizon_s", "s", "no adjustment or re-plan closer than this to the intercept"}, k.min_horizon_s, 0.0, 10.0);
    s.number({"catch_window_s", "s", "the catching state lasts from t_intercept - window to t_intercept + window"}, k.catch_window_s, 0.0, 10.0);
    s.number({"retreat_duration_s", "s", "minimum duration of the minimum-jerk return to q_home (stretched to 90 % of the limits)"}, k.retreat_duration_s, 0.0, 60.0, true);
    s.number({"give_up_after_s", "s", "back to idle when no plan exists this long after the track started"}, k.give_up_after_s, 0.0, 60.0);
    s.number({"joint_stale_s", "s", "joint state not refreshed for this long: safe stop"}, k.joint_stale_s, 0.0, 1.0);
    s.number({"ball_stale_s", "s", "no camera frame for this long while planning or executing: safe stop"}, k.ball_stale_s, 0.0, 10.0);
    s.number({"joint_jump_rad", "rad", "a joint moving more than this + max_joint_speed_rad_s * dt between two samples is an encoder jump: safe stop"}, k.joint_jump_rad, 0.0, 10.0);
    s.number({"max_joint_speed_rad_s", "rad/s", "joint speed allowed by the encoder-jump check"}, k.max_joint_speed_rad_s, 0.0, 100.0);
    s.number({"reference_bandwidth_rad_s", "rad/s", "bandwidth of the critically damped convergence to a joint reference (hold, retreat)"}, k.reference_bandwidth_rad_s, 0.0, 1000.0, true);
    s.number({"torque_rate_jerk_share", "", "torque interface: rate of M(q) x commanded acceleration <= share x dtau_max (0: off)"}, k.torque_rate_jerk_share, 0.0, 100.0);
    auto tr = s.sub("tracking");
    tr.vector<7>({"kp", "1/s^2", "torque interface tracking law qdd = qdd_ref + kp e + kd e': position gains (7 joints)"}, k.tracking.kp);
    tr.vector<7>({"kd", "1/s", "tracking law velocity gains (7 joints)"}, k.tracking.kd);
    tr.boolean({"friction_compensation", "", "add the friction model's torque to the command"}, k.tracking.friction_compensation);
    tr.finish();
    auto rf = s.sub("reflexes");  // control/reflexes.hpp; 0 turns a reflex off
    rf.number({"position_margin_rad", "rad", "trip when a measured joint position is this far beyond its limit (negative: inside)"}, k.reflexes.position_margin_rad, -1.0, 1.0);
    rf.number({"velocity_limit_fraction", "", "trip when a measured joint velocity exceeds this fraction of its limit (0: off)"}, k.reflexes.velocity_limit_fraction, 0.0, 10.0);
    rf.number({"torque_limit_fraction", "", "trip when a measured joint torque exceeds this fraction of its limit (0: off)"}, k.reflexes.torque_limit_fraction, 0.0, 10.0);
    rf.number({"tracking_error_rad", "rad", "trip when a joint is this far from the previous tick's command (0: off)"}, k.reflexes.tracking_error_rad, 0.0, 10.0);
    rf.number({"tcp_speed_mps", "m/s", "trip when the measured TCP speed exceeds this (0: off)"}, k.reflexes.tcp_speed_mps, 0.0, 100.0);
    rf.number({"elbow_speed_mps", "m/s", "trip when the measured elbow speed exceeds this (0: off)"}, k.reflexes.elbow_speed_mps, 0.0, 100.0);
    rf.vector<7>({"collision_torque_nm", "N m", "trip when the momentum observer's external-torque estimate exceeds this (7 joints; 0: that joint off)"}, k.reflexes.collision_torque_nm);
    rf.number({"observer_gain_per_s", "1/s", "the momentum observer's bandwidth K"}, k.reflexes.observer_gain_per_s, 0.0, 10000.0, true);
    rf.finish();
    s.finish();
  }
  {
    auto s = top.sub("intercept");
    auto& i = c.intercept;
    s.vector<3>({"shoulder_m", "m", "centre of the reachable shell (x, y, z, base frame)"}, i.shoulder_m);
    s.number({"r_min_m", "m", "inner radius of the reachable shell (must be below r_max_m)"}, i.r_min_m, 0.0, 2.0);
    s.number({"r_max_m", "m", "outer radius of the reachable shell"}, i.r_max_m, 0.0, 2.0, true);
    s.number({"z_min_m", "m", "lowest intercept height"}, i.z_min_m, -2.0, 3.0);
    s.number({"x_min_m", "m", "smallest intercept x (in front of the base)"}, i.x_min_m, -2.0, 3.0);
    s.vector<3>({"rest_point_m", "m", "the intercept nearest to this point is preferred"}, i.rest_point_m);
    s.number({"speed_weight_s", "s", "intercept score = |p - rest| + weight * |v_ball|"}, i.speed_weight_s, 0.0, 10.0);
    s.number({"min_lead_s", "s", "intercepts at least this far ahead"}, i.min_lead_s, 0.0, 10.0);
    s.number({"max_lead_s", "s", "intercepts at most this far ahead"}, i.max_lead_s, 0.0, 10.0, true);
    s.number({"scan_step_s", "s", "scan step along the predicted path"}, i.scan_step_s, 1e-4, 0.1);
    s.finish();
    if (i.r_min_m >= i.r_max_m)
      throw ConfigError{where(top.source(), top.node("intercept"), "intercept.r_min_m") + "must be below r_max_m"};
  }
  {
    auto s = top.sub("planner");
    auto& p = c.planner;
    auto w = s.sub("weights");
    w.number({"position", "1/m^2", "w_p: terminal |tcp - intercept|^2 / 2"}, p.weights.position, 0.0, 1e9, true);
    w.number({"velocity", "s^2/m^2", "w_v: terminal |J qd - v_hand|^2 / 2"}, p.weights.velocity, 0.0, 1e9);
    w.number({"acceleration", "", "r: running dt |qdd|^2 / 2"}, p.weights.acceleration, 0.0, 1e9, true);
    w.number({"joint_box", "", "penalty weight outside [q_min + margin, q_max - margin]"}, p.weights.joint_box, 0.0, 1e12);
    w.number({"joint_margin_rad", "rad", "margin of the joint box"}, p.weights.joint_margin_rad, 0.0, 1.0);
    w.number({"velocity_box", "", "penalty weight outside +- velocity_fraction qd_max"}, p.weights.velocity_box, 0.0, 1e12);
    w.number({"velocity_fraction", "", "joint velocity box as a fraction of qd_max"}, p.weights.velocity_fraction, 0.0, 1.0, true);
    w.number({"acceleration_fraction", "", "control box: |qdd| <= fraction * qdd_max"}, p.weights.acceleration_fraction, 0.0, 1.0, true);
    w.finish();
    s.number({"hand_velocity_fraction", "", "wanted hand velocity = fraction * ball velocity at the intercept"}, p.hand_velocity_fraction, 0.0, 1.0);
    s.number({"hand_speed_max_m_s", "m/s", "cap on the wanted hand speed"}, p.hand_speed_max_m_s, 0.0, 5.0);
    auto d = s.sub("ddp");
    d.integer({"max_iterations", "", "accepted DDP steps per solve"}, p.ddp.max_iterations, 1, 10000);
    d.number({"stop_expected_reduction", "", "converged when the expected cost reduction is below this"}, p.ddp.stop_expected_reduction, 0.0, 1e6);
    d.integer({"line_search_steps", "", "step sizes 1, 1/2, ..., 2^-(n-1)"}, p.ddp.line_search_steps, 1, 60);
    d.number({"regularisation_initial", "", "initial regularisation of Q_uu"}, p.ddp.regularisation_initial, 0.0, 1e9);
    d.number({"regularisation_max", "", "largest regularisation before the backward pass gives up"}, p.ddp.regularisation_max, 0.0, 1e30, true);
    d.finish();
    auto r = s.sub("retro_paper");
    r.number({"eta", "cost units", "temperature of the paper form: z = exp(-dV / eta)"}, p.paper.eta, 0.0, 1e12, true);
    r.number({"p_min", "", "floor of the passive-dynamics entries p(o_t)"}, p.paper.p_min, 0.0, 1.0, true);
    r.number({"step_scale", "", "multiplies delta u (1: the paper)"}, p.paper.step_scale, -1e6, 1e6);
    std::string metric = p.paper.metric == adjust::ControlMetric::q_uu ? "q_uu" : "cost_hessian";
    r.text({"metric", "", "control metric: q_uu (one-step Newton) or cost_hessian (the paper's R = l_uu)"}, metric, "q_uu, cost_hessian");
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
    q.integer({"line_search_steps", "", "trial lengths 1, 1/2, ..., 2^-(n-1) on the true cost; 0: the plain step"}, p.adjust_line_search_steps, 0, 30);
    q.number({"stale_below_step", "", "a shorter accepted step marks the linearisation stale (controller.retro_relinearise)"}, p.stale_below_step, 0.0, 1.0);
    q.finish();
    // Range-checked as an integer first (the generic message), then against the compiled-in list: the
    // planner exists only for those T (see kCatchHorizons).
    s.integer({"horizon_steps", "knots", "T, the plan's DDP knots (dt = time to intercept / T)"}, c.horizon_steps, 1, 100000,
              catch_horizons_text());
    if (!is_catch_horizon(c.horizon_steps))
      throw ConfigError{where(top.source(), s.node("horizon_steps"), "planner.horizon_steps") + "unsupported value " +
                        std::to_string(c.horizon_steps) + " (the planner is built for T = " + catch_horizons_text() +
                        ")"};
    s.finish();
  }
  {
    auto s = top.sub("tracker");
    auto& t = c.tracker.settings;
    s.number({"measurement_sigma_m", "m", "camera noise the EKF assumes"}, t.measurement_sigma_m, 0.0, 1.0, true);
    s.number({"process_noise_m2_s3", "m^2/s^3", "white-acceleration process noise density"}, t.process_noise_m2_s3, 0.0, 1e6);
    s.number({"gate_chi2", "", "chi-square gate on the innovation (outlier rejection)"}, t.gate_chi2, 0.0, 1e6, true);
    s.integer({"init_observations", "frames", "frames used to initialise a track"}, t.init_observations, 3, belief::kMaxInitObservations);
    s.number({"max_coast_s", "s", "a track without frames for this long is dropped"}, t.max_coast_s, 0.0, 10.0, true);
    s.finish();
  }
  {
    auto s = top.sub("camera");
    auto& cam = c.sim.camera;
    s.number({"rate_hz", "Hz", "simulated camera frame rate"}, cam.rate_hz, 1.0, 1000.0);
    s.number({"latency_s", "s", "simulated camera latency"}, cam.latency_s, 0.0, 1.0);
    s.number({"noise_std_m", "m", "simulated camera noise (standard deviation per axis)"}, cam.noise_std_m, 0.0, 1.0);
    s.number({"dropout_probability", "", "probability that a frame is dropped"}, cam.dropout_probability, 0.0, 1.0);
    s.number({"outlier_probability", "", "probability that a frame is an outlier"}, cam.outlier_probability, 0.0, 1.0);
    s.finish();
  }
  {
    auto s = top.sub("events");
    auto& e = c.sim.plant.events;
    s.number({"catch_radius_m", "m", "the ball counts as caught within this distance of the TCP"}, e.catch_radius_m, 0.0, 1.0, true);
    s.number({"catch_max_relative_speed_mps", "m/s", "and at most this relative speed"}, e.catch_max_relative_speed_mps, 0.0, 100.0, true);
    s.finish();
  }
  {
    auto s = top.sub("throw");
    auto& t = c.default_throw;
    s.number({"release_time_s", "s", "release time of the default throw"}, t.release_time_s, 0.0, 10.0);
    s.vector<3>({"position_m", "m", "release position of the default throw"}, t.position_m);
    s.vector<3>({"velocity_mps", "m/s", "release velocity of the default throw"}, t.velocity_mps);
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

std::vector<ConfigKeyInfo> describe_catch_config() {
  std::vector<ConfigKeyInfo> keys;
  CatchConfig c = default_catch_config();
  Section top(YAML::Node(), "(schema)", "", &keys);
  try {
    read_config(top, c);
  } catch (const ConfigError&) {
    // Only a built-in default outside its own range stops the walk; the reference test then shows it.
  }
  return keys;
}

std::string load_catch_config(const std::string& path, CatchConfig& out) {
  std::ifstream f(path);
  if (!f) return path + ": cannot open the config file";
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_catch_config(ss.str(), path, out);
}

}  // namespace retro::tools
