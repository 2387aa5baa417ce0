// The CVODE arm-and-ball plant (docs/plant.md).
#include "retro/sim/plant.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "arm_dynamics.hpp"

namespace retro::sim {

namespace {

constexpr int kJ = 7;
constexpr int kQ = 0;
constexpr int kQd = 7;
constexpr int kBallP = 14;
constexpr int kBallV = 17;
constexpr int kStates = 20;
constexpr double kTimeEps = 1e-12;  // s; stop times closer than this are the same instant

bool finite3(const Eigen::Vector3d& v) { return v.allFinite(); }

std::string fmt(const char* f, double a) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

}  // namespace

double BallConfig::drag_constant_per_m() const noexcept {
  const double area = std::numbers::pi * radius_m * radius_m;
  return 0.5 * air_density_kgpm3 * drag_coefficient * area / mass_kg;
}

std::string validate_config(const PlantConfig& c) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!positive(c.ball.mass_kg)) return "ball.mass_kg must be > 0";
  if (!positive(c.ball.radius_m)) return "ball.radius_m must be > 0";
  if (!nonneg(c.ball.drag_coefficient)) return "ball.drag_coefficient must be >= 0";
  if (!nonneg(c.ball.air_density_kgpm3)) return "ball.air_density_kgpm3 must be >= 0";
  if (!finite3(c.ball.gravity_mps2)) return "ball.gravity_mps2 must be finite";
  if (!positive(c.actuator.torque_lag_s)) return "actuator.torque_lag_s must be > 0";
  if (!positive(c.actuator.drive_rate_hz) || c.actuator.drive_rate_hz > 1e6)
    return "actuator.drive_rate_hz must be in (0, 1e6]";
  if (!positive(c.actuator.command_period_s)) return "actuator.command_period_s must be > 0";
  if (!c.actuator.position_kp.allFinite() || (c.actuator.position_kp.array() < 0).any())
    return "actuator.position_kp must be finite and >= 0";
  if (!c.actuator.position_kd.allFinite() || (c.actuator.position_kd.array() < 0).any())
    return "actuator.position_kd must be finite and >= 0";
  if (!c.actuator.velocity_kv.allFinite() || (c.actuator.velocity_kv.array() < 0).any())
    return "actuator.velocity_kv must be finite and >= 0";
  if (!positive(c.integrator.relative_tolerance) || c.integrator.relative_tolerance >= 1.0)
    return "integrator.relative_tolerance must be in (0, 1)";
  if (!positive(c.integrator.absolute_tolerance)) return "integrator.absolute_tolerance must be > 0";
  if (!nonneg(c.integrator.ball_relative_tolerance) || c.integrator.ball_relative_tolerance >= 1.0)
    return "integrator.ball_relative_tolerance must be in [0, 1)";
  if (!positive(c.integrator.absolute_tolerance_velocity))
    return "integrator.absolute_tolerance_velocity must be > 0";
  if (c.integrator.max_steps_per_call < 1) return "integrator.max_steps_per_call must be >= 1";
  if (!nonneg(c.integrator.max_step_s)) return "integrator.max_step_s must be >= 0";
  if (!positive(c.integrator.newton_matrix_max_delta_gamma))
    return "integrator.newton_matrix_max_delta_gamma must be > 0";
  if (c.integrator.newton_matrix_frequency < 1) return "integrator.newton_matrix_frequency must be >= 1";
  if (!positive(c.events.catch_radius_m)) return "events.catch_radius_m must be > 0";
  if (!nonneg(c.events.catch_max_relative_speed_mps)) return "events.catch_max_relative_speed_mps must be >= 0";
  if (!finite3(c.events.catch_offset_m)) return "events.catch_offset_m must be finite";
  if (!std::isfinite(c.events.floor_height_m)) return "events.floor_height_m must be finite";
  if (!nonneg(c.events.link_margin_m)) return "events.link_margin_m must be >= 0";
  if (!nonneg(c.events.base_radius_m)) return "events.base_radius_m must be >= 0";
  if (!nonneg(c.events.base_height_m)) return "events.base_height_m must be >= 0";
  return {};
}

struct Plant::Impl {
  explicit Impl(const PlantConfig& c) : cfg(c), config_error(validate_config(c)) {
    drag_k = cfg.ball.drag_constant_per_m();
    const int s = static_cast<int>(arm.spheres().size());
    sphere_count = s;
    root_count = 2 + 2 * kJ + 2 * s;
    centers.resize(static_cast<std::size_t>(s));
    roots_found.assign(static_cast<std::size_t>(root_count), 0);
    roots_dir.assign(static_cast<std::size_t>(root_count), -1);
  }
  ~Impl() { destroy(); }

  PlantConfig cfg;
  std::string config_error;
  detail::ArmDynamics arm;
  double drag_k = 0.0;
  int sphere_count = 0;
  int root_count = 0;

  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix jac_matrix = nullptr;
  SUNLinearSolver linear_solver = nullptr;
  void* cvode = nullptr;

  bool initialized = false;
  bool failed = false;
  bool need_reinit = true;
  double root_restart_t = -1.0;  // the time a cvRcheck2 failure was last answered by a restart (advance)
  double t = 0.0;
  DriveMode mode = DriveMode::braked;
  JointVector command = JointVector::Zero();
  JointVector demand = JointVector::Zero();
  // The actuator lag in closed form: over a segment of constant demand starting at t_seg from tau_seg,
  // tau_act(t) = demand + (tau_seg - demand) exp(-(t - t_seg) / T). Exact, and keeps the lag transient
  // out of CVODE's error control (it is not a state).
  JointVector tau_seg = JointVector::Zero();
  double t_seg = 0.0;
  // Position interpolation (CSP): from q_from at t_cmd to q_to one command period later.
  JointVector q_from = JointVector::Zero();
  JointVector q_to = JointVector::Zero();
  double t_cmd = 0.0;
  double drive_t0 = 0.0;
  long drive_next = 0;

  double model_payload_kg = arm.payload_mass();  // the model's payload, restored by reset()
  bool payload_changed = false;
  int force_link = -1;  // external force (set_external_force); -1: none
  Eigen::Vector3d force_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d force = Eigen::Vector3d::Zero();

  bool have_throw = false;
  BallThrow ball_throw;
  BallPhase phase = BallPhase::none;
  Eigen::Vector3d ball_rest_p = Eigen::Vector3d::Zero();  // held / landed position
  Eigen::Vector3d caught_offset_local = Eigen::Vector3d::Zero();

  std::vector<PlantEvent> events;
  PlantStats stats;
  PlantStats stats_before_reinit;
  std::string message;
  std::string cvode_message;
  PlantState state;

  std::vector<Eigen::Vector3d> centers;
  std::vector<int> roots_found;
  std::vector<int> roots_dir;
  std::array<double, kStates> rtol{};
  std::array<double, kStates> atol{};

  double* Y() { return N_VGetArrayPointer(y); }

  void destroy() {
    if (cvode) CVodeFree(&cvode);
    if (linear_solver) SUNLinSolFree(linear_solver);
    if (jac_matrix) SUNMatDestroy(jac_matrix);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
    cvode = nullptr;
    linear_solver = nullptr;
    jac_matrix = nullptr;
    y = nullptr;
    ctx = nullptr;
  }

  double drive_period() const { return 1.0 / cfg.actuator.drive_rate_hz; }
  double drive_time(long k) const { return drive_t0 + static_cast<double>(k) * drive_period(); }
  bool loop_mode() const {
    return mode == DriveMode::position || mode == DriveMode::velocity || mode == DriveMode::quick_stop;
  }

  JointVector tau_at(double ts) const {
    const double decay = std::exp(-(ts - t_seg) / cfg.actuator.torque_lag_s);
    return demand + (tau_seg - demand) * decay;
  }
  void set_demand(const JointVector& d) {
    tau_seg = tau_at(t);
    t_seg = t;
    demand = d;
  }

  void saturate(JointVector& tau) const {
    if (!cfg.actuator.saturate_torque) return;
    tau = tau.cwiseMax(-arm.tau_max()).cwiseMin(arm.tau_max());
  }

  // The drive's torque demand from the state at time `ts` (position/velocity/quick-stop loops).
  void sample_demand(double ts) {
    const double* yy = Y();
    const Eigen::Map<const JointVector> q(yy + kQ), qd(yy + kQd);
    JointVector tau = JointVector::Zero();
    const auto& a = cfg.actuator;
    switch (mode) {
      case DriveMode::braked: tau.setZero(); break;
      case DriveMode::torque: tau = command; break;
      case DriveMode::position: {
        const double alpha = std::clamp((ts - t_cmd) / a.command_period_s, 0.0, 1.0);
        const JointVector q_ref = q_from + alpha * (q_to - q_from);
        const JointVector qd_ref = alpha < 1.0 ? JointVector((q_to - q_from) / a.command_period_s)
                                               : JointVector(JointVector::Zero());
        tau = a.position_kp.cwiseProduct(q_ref - q) + a.position_kd.cwiseProduct(qd_ref - qd);
        break;
      }
      case DriveMode::velocity: tau = a.velocity_kv.cwiseProduct(command - qd); break;
      case DriveMode::quick_stop: tau = -a.velocity_kv.cwiseProduct(qd); break;
    }
    if (a.drive_gravity_feedforward && loop_mode()) {
      JointVector g;
      arm.gravity(q, g);
      tau += g;
    }
    saturate(tau);
    set_demand(tau);
  }

  // ---- CVODE callbacks -------------------------------------------------------------------------------
  static int rhs(double tt, N_Vector yv, N_Vector ydot, void* user) {
    auto& s = *static_cast<Impl*>(user);
    const double* yy = N_VGetArrayPointer(yv);
    double* d = N_VGetArrayPointer(ydot);
    const Eigen::Map<const JointVector> q(yy + kQ), qd(yy + kQd);
    Eigen::Map<JointVector> dq(d + kQ), dqd(d + kQd);
    if (s.mode == DriveMode::braked) {
      dq.setZero();
      dqd.setZero();
    } else {
      JointVector tau_net = s.tau_at(tt);
      if (s.cfg.actuator.friction_enabled) {
        JointVector tf;
        s.arm.friction(qd, tf);
        tau_net -= tf;
      }
      if (s.force_link >= 0) {
        JointVector te;
        s.arm.force_torque(q, s.force_link, s.force_point, s.force, te);
        tau_net += te;
      }
      JointVector qdd;
      if (!s.arm.forward_dynamics(q, qd, tau_net, qdd)) return -1;
      dq = qd;
      dqd = qdd;
    }
    Eigen::Map<Eigen::Vector3d> dp(d + kBallP), dv(d + kBallV);
    if (s.phase == BallPhase::flying) {
      const Eigen::Map<const Eigen::Vector3d> v(yy + kBallV);
      dp = v;
      dv = s.cfg.ball.gravity_mps2 - s.drag_k * v.norm() * v;
    } else {
      dp.setZero();
      dv.setZero();
    }
    for (int i = 0; i < kStates; ++i)
      if (!std::isfinite(d[i])) return -1;  // unrecoverable: surfaces as rhs_failure
    return 0;
  }

  // Catch sphere centre (TCP + R * offset) and its velocity.
  void catch_point(const JointVector& q, const JointVector& qd, Eigen::Vector3d& c, Eigen::Vector3d& cv) {
    Eigen::Vector3d p, v;
    arm.tcp(q, qd, p, v);
    if (cfg.events.catch_offset_m.isZero(0.0)) {
      c = p;
    } else {
      Eigen::Matrix3d r;
      arm.tcp_pose(q, p, r);
      c = p + r * cfg.events.catch_offset_m;
    }
    cv = v;
  }

  static double base_distance(const Eigen::Vector3d& c, double radius, double height) {
    // Signed distance from point c to the capped cylinder {rho <= radius, 0 <= z <= height}.
    const double rho = std::hypot(c.x(), c.y());
    const double dx = rho - radius;
    const double dz = std::abs(c.z() - 0.5 * height) - 0.5 * height;
    const double outside = std::hypot(std::max(dx, 0.0), std::max(dz, 0.0));
    return std::min(std::max(dx, dz), 0.0) + outside;
  }

  void eval_roots(const double* yy, double* g) {
    const Eigen::Map<const JointVector> q(yy + kQ), qd(yy + kQd);
    const Eigen::Map<const Eigen::Vector3d> p(yy + kBallP);
    const auto& e = cfg.events;
    (void)qd;
    Eigen::Vector3d tcp_p;
    Eigen::Matrix3d tcp_r;
    arm.kinematics(q, tcp_p, tcp_r, centers);  // one forward-kinematics pass for all geometric roots
    if (phase == BallPhase::flying) {
      const Eigen::Vector3d c = tcp_p + tcp_r * e.catch_offset_m;
      g[0] = (p - c).squaredNorm() - e.catch_radius_m * e.catch_radius_m;
      g[1] = p.z() - cfg.ball.radius_m - e.floor_height_m;
    } else {
      g[0] = 1.0;
      g[1] = 1.0;
    }
    for (int j = 0; j < kJ; ++j) {
      g[2 + j] = q(j) - arm.q_min()(j);
      g[2 + kJ + j] = arm.q_max()(j) - q(j);
    }
    if (sphere_count > 0) {
      const auto& sp = arm.spheres();
      for (int k = 0; k < sphere_count; ++k) {
        const auto& c = centers[static_cast<std::size_t>(k)];
        const double r = sp[static_cast<std::size_t>(k)].radius_m;
        g[2 + 2 * kJ + k] = c.z() - r - e.floor_height_m - e.link_margin_m;
        g[2 + 2 * kJ + sphere_count + k] =
            sp[static_cast<std::size_t>(k)].link >= e.base_check_first_link
                ? base_distance(c, e.base_radius_m, e.base_height_m) - r - e.link_margin_m
                : 1.0;
      }
    }
  }

  static int roots(double, N_Vector yv, double* g, void* user) {
    auto& s = *static_cast<Impl*>(user);
    s.eval_roots(N_VGetArrayPointer(yv), g);
    for (int i = 0; i < s.root_count; ++i)
      if (!std::isfinite(g[i])) return -1;
    return 0;
  }

  static int jacobian(double tt, N_Vector yv, N_Vector, SUNMatrix jm, void* user, N_Vector, N_Vector, N_Vector) {
    auto& s = *static_cast<Impl*>(user);
    const double* yy = N_VGetArrayPointer(yv);
    SUNMatZero(jm);
    auto set = [&](int r, int c, double v) { SM_ELEMENT_D(jm, r, c) = v; };
    if (s.mode != DriveMode::braked) {
      const Eigen::Map<const JointVector> q(yy + kQ), qd(yy + kQd);
      JointVector tau_net = s.tau_at(tt);
      JointVector dfric = JointVector::Zero();
      if (s.cfg.actuator.friction_enabled) {
        JointVector tf;
        s.arm.friction(qd, tf);
        tau_net -= tf;
        s.arm.friction_derivative(qd, dfric);  // Gaz friction is diagonal in qd
      }
      Eigen::Matrix<double, 7, 7> aq, aqd, atau;
      s.arm.forward_dynamics_derivatives(q, qd, tau_net, aq, aqd, atau);
      const Eigen::Matrix<double, 7, 7> aqd_total = aqd - atau * dfric.asDiagonal();
      for (int r = 0; r < kJ; ++r) {
        set(kQ + r, kQd + r, 1.0);
        for (int c = 0; c < kJ; ++c) {
          set(kQd + r, kQ + c, aq(r, c));
          set(kQd + r, kQd + c, aqd_total(r, c));
        }
      }
    }
    if (s.phase == BallPhase::flying) {
      const Eigen::Map<const Eigen::Vector3d> v(yy + kBallV);
      const double speed = v.norm();
      Eigen::Matrix3d dv = -s.drag_k * speed * Eigen::Matrix3d::Identity();
      if (speed > 0.0) dv -= s.drag_k * (v * v.transpose()) / speed;
      for (int r = 0; r < 3; ++r) {
        set(kBallP + r, kBallV + r, 1.0);
        for (int c = 0; c < 3; ++c) set(kBallV + r, kBallV + c, dv(r, c));
      }
    }
    return 0;
  }

  // Per-component tolerances: ewt_i = 1 / (rtol_i |y_i| + atol_i) (CVODE's weight, component-wise rtol).
  static int error_weights(N_Vector yv, N_Vector ewt, void* user) {
    auto& s = *static_cast<Impl*>(user);
    const double* yy = N_VGetArrayPointer(yv);
    double* w = N_VGetArrayPointer(ewt);
    for (int i = 0; i < kStates; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double d = s.rtol[k] * std::abs(yy[i]) + s.atol[k];
      if (!(d > 0.0)) return -1;
      w[i] = 1.0 / d;
    }
    return 0;
  }

  static void error_handler(int, const char* module, const char* function, char* msg, void* user) {
    auto& s = *static_cast<Impl*>(user);
    s.cvode_message = std::string(module ? module : "CVODE") + "/" + (function ? function : "?") + ": " +
                      (msg ? msg : "");
  }

  // ---- setup -----------------------------------------------------------------------------------------
  PlantStatus create() {
    if (cvode) return PlantStatus::ok;
    if (SUNContext_Create(nullptr, &ctx) != 0) return fail_setup("SUNContext_Create failed");
    y = N_VNew_Serial(kStates, ctx);
    if (!y) return fail_setup("N_VNew_Serial failed");
    N_VConst(0.0, y);
    cvode = CVodeCreate(CV_BDF, ctx);
    if (!cvode) return fail_setup("CVodeCreate failed");
    if (CVodeSetErrHandlerFn(cvode, &Impl::error_handler, this) != CV_SUCCESS)
      return fail_setup("CVodeSetErrHandlerFn failed");
    if (CVodeInit(cvode, &Impl::rhs, 0.0, y) != CV_SUCCESS) return fail_setup("CVodeInit failed");
    if (CVodeSetUserData(cvode, this) != CV_SUCCESS) return fail_setup("CVodeSetUserData failed");
    const auto& ic = cfg.integrator;
    for (int i = 0; i < kStates; ++i) {
      const bool velocity = (i >= kQd && i < kQd + kJ) || i >= kBallV;
      const bool ball = i >= kBallP;
      atol[static_cast<std::size_t>(i)] = velocity ? ic.absolute_tolerance_velocity : ic.absolute_tolerance;
      rtol[static_cast<std::size_t>(i)] = ball && ic.ball_relative_tolerance > 0.0
                                              ? std::min(ic.ball_relative_tolerance, ic.relative_tolerance)
                                              : ic.relative_tolerance;
    }
    if (CVodeWFtolerances(cvode, &Impl::error_weights) != CV_SUCCESS) return fail_setup("CVodeWFtolerances failed");
    jac_matrix = SUNDenseMatrix(kStates, kStates, ctx);
    if (!jac_matrix) return fail_setup("SUNDenseMatrix failed");
    linear_solver = SUNLinSol_Dense(y, jac_matrix, ctx);
    if (!linear_solver) return fail_setup("SUNLinSol_Dense failed");
    if (CVodeSetLinearSolver(cvode, linear_solver, jac_matrix) != CV_SUCCESS)
      return fail_setup("CVodeSetLinearSolver failed");
    if (ic.jacobian == JacobianKind::analytic && CVodeSetJacFn(cvode, &Impl::jacobian) != CV_SUCCESS)
      return fail_setup("CVodeSetJacFn failed");
    if (CVodeSetMaxNumSteps(cvode, ic.max_steps_per_call) != CV_SUCCESS)
      return fail_setup("CVodeSetMaxNumSteps failed");
    if (CVodeSetDeltaGammaMaxLSetup(cvode, ic.newton_matrix_max_delta_gamma) != CV_SUCCESS)
      return fail_setup("CVodeSetDeltaGammaMaxLSetup failed");
    if (CVodeSetLSetupFrequency(cvode, ic.newton_matrix_frequency) != CV_SUCCESS)
      return fail_setup("CVodeSetLSetupFrequency failed");
    if (ic.max_step_s > 0.0 && CVodeSetMaxStep(cvode, ic.max_step_s) != CV_SUCCESS)
      return fail_setup("CVodeSetMaxStep failed");
    if (CVodeRootInit(cvode, root_count, &Impl::roots) != CV_SUCCESS) return fail_setup("CVodeRootInit failed");
    if (CVodeSetRootDirection(cvode, roots_dir.data()) != CV_SUCCESS)
      return fail_setup("CVodeSetRootDirection failed");
    CVodeSetNoInactiveRootWarn(cvode);
    return PlantStatus::ok;
  }

  PlantStatus fail_setup(const char* what) {
    message = std::string("plant setup: ") + what + (cvode_message.empty() ? "" : " (" + cvode_message + ")");
    destroy();
    return PlantStatus::solver_failure;
  }

  void accumulate_stats() {
    if (!cvode) return;
    long v = 0;
    PlantStats cur;
    if (CVodeGetNumSteps(cvode, &v) == CV_SUCCESS) cur.steps = v;
    if (CVodeGetNumRhsEvals(cvode, &v) == CV_SUCCESS) cur.rhs_evaluations = v;
    if (CVodeGetNumJacEvals(cvode, &v) == CV_SUCCESS) cur.jacobian_evaluations = v;
    if (CVodeGetNumGEvals(cvode, &v) == CV_SUCCESS) cur.root_evaluations = v;
    stats.steps = stats_before_reinit.steps + cur.steps;
    stats.rhs_evaluations = stats_before_reinit.rhs_evaluations + cur.rhs_evaluations;
    stats.jacobian_evaluations = stats_before_reinit.jacobian_evaluations + cur.jacobian_evaluations;
    stats.root_evaluations = stats_before_reinit.root_evaluations + cur.root_evaluations;
  }

  PlantStatus reinit() {
    accumulate_stats();
    stats_before_reinit = stats;
    if (CVodeReInit(cvode, t, y) != CV_SUCCESS) {
      failed = true;
      message = "CVodeReInit failed at t = " + fmt("%.9g s", t) + ": " + cvode_message;
      return PlantStatus::solver_failure;
    }
    ++stats.reinitialisations;
    stats_before_reinit.reinitialisations = stats.reinitialisations;
    need_reinit = false;
    return PlantStatus::ok;
  }

  // Conditions already violated at time t (no crossing to find): recorded as events at t.
  void record_initial_violations(bool ball_only) {
    std::vector<double> g(static_cast<std::size_t>(root_count));
    eval_roots(Y(), g.data());
    const int first = 0;
    const int last = ball_only ? 2 : root_count;
    for (int i = first; i < last; ++i)
      if (g[static_cast<std::size_t>(i)] < 0.0) handle_root(i);
  }

  void handle_root(int i) {
    double* yy = Y();
    const Eigen::Map<const JointVector> q(yy + kQ), qd(yy + kQd);
    PlantEvent ev;
    ev.time_s = t;
    if (i == 0) {
      if (phase != BallPhase::flying) return;
      Eigen::Vector3d c, cv;
      catch_point(q, qd, c, cv);
      const Eigen::Map<const Eigen::Vector3d> p(yy + kBallP), v(yy + kBallV);
      ev.value = (v - cv).norm();
      if (ev.value <= cfg.events.catch_max_relative_speed_mps) {
        ev.kind = EventKind::ball_caught;
        Eigen::Vector3d tp;
        Eigen::Matrix3d r;
        arm.tcp_pose(q, tp, r);
        caught_offset_local = r.transpose() * (p - tp);
        phase = BallPhase::caught;
        need_reinit = true;
      } else {
        ev.kind = EventKind::ball_catch_too_fast;
      }
    } else if (i == 1) {
      if (phase != BallPhase::flying) return;
      ev.kind = EventKind::ball_floor;
      const Eigen::Map<const Eigen::Vector3d> v(yy + kBallV);
      ev.value = v.norm();
      ball_rest_p = Eigen::Map<const Eigen::Vector3d>(yy + kBallP);
      Eigen::Map<Eigen::Vector3d>(yy + kBallV).setZero();
      phase = BallPhase::landed;
      need_reinit = true;
    } else if (i < 2 + kJ) {
      ev.kind = EventKind::joint_lower_limit;
      ev.index = i - 2;
      ev.value = q(ev.index);
    } else if (i < 2 + 2 * kJ) {
      ev.kind = EventKind::joint_upper_limit;
      ev.index = i - 2 - kJ;
      ev.value = q(ev.index);
    } else if (i < 2 + 2 * kJ + sphere_count) {
      ev.kind = EventKind::link_floor;
      ev.index = i - 2 - 2 * kJ;
    } else {
      ev.kind = EventKind::link_base;
      ev.index = i - 2 - 2 * kJ - sphere_count;
    }
    events.push_back(ev);
  }

  PlantStatus map_failure(int flag) {
    failed = true;
    PlantStatus st = PlantStatus::solver_failure;
    const char* what = "solver failure";
    switch (flag) {
      case CV_TOO_MUCH_WORK: st = PlantStatus::too_much_work; what = "too much work (max_steps_per_call reached)"; break;
      case CV_TOO_MUCH_ACC: st = PlantStatus::too_much_accuracy; what = "tolerances too tight"; break;
      case CV_ERR_FAILURE: st = PlantStatus::error_test_failure; what = "repeated error test failures"; break;
      case CV_CONV_FAILURE: st = PlantStatus::convergence_failure; what = "repeated convergence failures"; break;
      case CV_RHSFUNC_FAIL:
      case CV_FIRST_RHSFUNC_ERR:
      case CV_REPTD_RHSFUNC_ERR:
      case CV_UNREC_RHSFUNC_ERR:
      case CV_RTFUNC_FAIL: st = PlantStatus::rhs_failure; what = "non-finite right-hand side or root function"; break;
      default: break;
    }
    char* name = CVodeGetReturnFlagName(flag);
    message = std::string("CVODE failed at t = ") + fmt("%.9g s", t) + ": " + what + " [" +
              (name ? name : "?") + "]" + (cvode_message.empty() ? "" : ": " + cvode_message);
    std::free(name);
    return st;
  }

  void update_state() {
    const double* yy = Y();
    state.time_s = t;
    state.q = Eigen::Map<const JointVector>(yy + kQ);
    state.qd = Eigen::Map<const JointVector>(yy + kQd);
    state.tau_act = tau_at(t);
    state.tau_demand = demand;
    state.ball_phase = phase;
    Eigen::Vector3d tp, tv = Eigen::Vector3d::Zero();
    Eigen::Matrix3d tr;
    if (phase == BallPhase::caught) {
      arm.tcp(state.q, state.qd, tp, tv);
    } else {
      arm.tcp_pose(state.q, tp, tr);
    }
    state.tcp_position_m = tp;
    switch (phase) {
      case BallPhase::none:
        state.ball_position_m.setZero();
        state.ball_velocity_mps.setZero();
        break;
      case BallPhase::held:
      case BallPhase::landed:
        state.ball_position_m = ball_rest_p;
        state.ball_velocity_mps.setZero();
        break;
      case BallPhase::flying:
        state.ball_position_m = Eigen::Map<const Eigen::Vector3d>(yy + kBallP);
        state.ball_velocity_mps = Eigen::Map<const Eigen::Vector3d>(yy + kBallV);
        break;
      case BallPhase::caught: {
        Eigen::Matrix3d r;
        arm.tcp_pose(state.q, tp, r);
        state.ball_position_m = tp + r * caught_offset_local;
        state.ball_velocity_mps = tv;
        break;
      }
    }
  }
};

Plant::Plant(const PlantConfig& config) : impl_(std::make_unique<Impl>(config)) {}
Plant::~Plant() = default;

const std::string& Plant::config_error() const noexcept { return impl_->config_error; }
const PlantConfig& Plant::config() const noexcept { return impl_->cfg; }

PlantStatus Plant::reset(const JointVector& q, const JointVector& qd, const JointVector& tau_act, double time_s) {
  auto& s = *impl_;
  s.initialized = false;
  if (!s.config_error.empty()) {
    s.message = "invalid plant config: " + s.config_error;
    return PlantStatus::invalid_argument;
  }
  if (!q.allFinite() || !qd.allFinite() || !tau_act.allFinite() || !std::isfinite(time_s)) {
    s.message = "reset: non-finite initial state or time";
    return PlantStatus::invalid_argument;
  }
  s.cvode_message.clear();
  if (const PlantStatus st = s.create(); st != PlantStatus::ok) return st;
  double* yy = s.Y();
  Eigen::Map<JointVector>(yy + kQ) = q;
  Eigen::Map<JointVector>(yy + kQd) = qd;
  Eigen::Map<Eigen::Vector3d>(yy + kBallP).setZero();
  Eigen::Map<Eigen::Vector3d>(yy + kBallV).setZero();
  s.t = time_s;
  s.mode = DriveMode::braked;
  s.command.setZero();
  s.demand.setZero();
  s.tau_seg = tau_act;
  s.t_seg = time_s;
  s.q_from = q;
  s.q_to = q;
  s.t_cmd = time_s;
  s.drive_t0 = time_s;
  s.drive_next = 0;
  s.have_throw = false;
  s.phase = BallPhase::none;
  s.force_link = -1;
  if (s.payload_changed) s.arm.set_payload_mass(s.model_payload_kg);
  s.payload_changed = false;
  s.events.clear();
  s.stats = {};
  s.stats_before_reinit = {};
  s.message.clear();
  s.failed = false;
  s.need_reinit = true;
  if (const PlantStatus st = s.reinit(); st != PlantStatus::ok) return st;
  s.stats = {};
  s.stats_before_reinit = {};
  s.record_initial_violations(false);
  s.initialized = true;
  s.update_state();
  return PlantStatus::ok;
}

PlantStatus Plant::set_throw(const BallThrow& b) {
  auto& s = *impl_;
  if (!s.initialized) return PlantStatus::not_initialized;
  if (!std::isfinite(b.release_time_s) || !b.position_m.allFinite() || !b.velocity_mps.allFinite()) {
    s.message = "set_throw: non-finite release time, position or velocity";
    return PlantStatus::invalid_argument;
  }
  if (b.release_time_s < s.t - kTimeEps) {
    s.message = "set_throw: release time " + fmt("%.9g s", b.release_time_s) + " is before the plant time " +
                fmt("%.9g s", s.t);
    return PlantStatus::invalid_argument;
  }
  s.ball_throw = b;
  s.have_throw = true;
  s.phase = BallPhase::held;
  s.ball_rest_p = b.position_m;
  Eigen::Map<Eigen::Vector3d>(s.Y() + kBallP) = b.position_m;
  Eigen::Map<Eigen::Vector3d>(s.Y() + kBallV).setZero();
  s.need_reinit = true;
  s.update_state();
  return PlantStatus::ok;
}

PlantStatus Plant::set_drive_mode(DriveMode mode) {
  auto& s = *impl_;
  if (!s.initialized) return PlantStatus::not_initialized;
  if (mode == s.mode) return PlantStatus::ok;
  const double* yy = s.Y();
  const Eigen::Map<const JointVector> q(yy + kQ);
  if (mode == DriveMode::braked) {
    Eigen::Map<JointVector>(s.Y() + kQd).setZero();  // the brakes clamp the joints
    s.need_reinit = true;
  }
  if (s.mode == DriveMode::braked) s.need_reinit = true;  // the arm dynamics switch on
  s.mode = mode;
  s.command.setZero();
  if (mode == DriveMode::position) {
    s.command = q;
    s.q_from = q;
    s.q_to = q;
    s.t_cmd = s.t;
  }
  if (mode == DriveMode::braked || mode == DriveMode::torque) {
    s.set_demand(JointVector::Zero());
  } else {
    s.sample_demand(s.t);
  }
  // The drive loop restarts its sample grid now.
  s.drive_t0 = s.t;
  s.drive_next = s.loop_mode() ? 1 : 0;
  s.update_state();
  return PlantStatus::ok;
}

PlantStatus Plant::set_command(const JointVector& value) {
  auto& s = *impl_;
  if (!s.initialized) return PlantStatus::not_initialized;
  if (!value.allFinite()) {
    s.message = "set_command: non-finite command";
    return PlantStatus::invalid_argument;
  }
  switch (s.mode) {
    case DriveMode::braked:
    case DriveMode::quick_stop: return PlantStatus::ok;  // ignored
    case DriveMode::torque:
    {
      s.command = value;
      JointVector d = value;
      s.saturate(d);
      s.set_demand(d);
      break;
    }
    case DriveMode::position: {
      const double alpha = std::clamp((s.t - s.t_cmd) / s.cfg.actuator.command_period_s, 0.0, 1.0);
      s.q_from = s.q_from + alpha * (s.q_to - s.q_from);
      s.q_to = value;
      s.t_cmd = s.t;
      s.command = value;
      break;
    }
    case DriveMode::velocity: s.command = value; break;
  }
  s.state.tau_demand = s.demand;
  return PlantStatus::ok;
}

PlantStatus Plant::advance_to(double t_end) {
  auto& s = *impl_;
  if (!s.initialized) return PlantStatus::not_initialized;
  if (s.failed) return PlantStatus::failed;
  if (!std::isfinite(t_end) || t_end < s.t - kTimeEps) {
    s.message = "advance_to: end time " + fmt("%.9g s", t_end) + " is before the plant time " + fmt("%.9g s", s.t);
    return PlantStatus::invalid_argument;
  }
  // Bounded: every pass either integrates to a later stop time or consumes one discrete action.
  auto release_if_due = [&s] {
    if (s.phase == BallPhase::held && s.ball_throw.release_time_s <= s.t + kTimeEps) {
      Eigen::Map<Eigen::Vector3d>(s.Y() + kBallP) = s.ball_throw.position_m;
      Eigen::Map<Eigen::Vector3d>(s.Y() + kBallV) = s.ball_throw.velocity_mps;
      s.phase = BallPhase::flying;
      s.need_reinit = true;
      s.record_initial_violations(true);
      return true;
    }
    return false;
  };
  while (t_end - s.t > kTimeEps) {
    if (release_if_due()) continue;
    if (s.loop_mode()) {
      while (s.drive_time(s.drive_next) <= s.t + kTimeEps) {
        s.sample_demand(s.t);
        ++s.drive_next;
      }
    }
    double t_next = t_end;
    if (s.loop_mode()) t_next = std::min(t_next, s.drive_time(s.drive_next));
    if (s.phase == BallPhase::held) t_next = std::min(t_next, s.ball_throw.release_time_s);
    if (t_next - s.t <= kTimeEps) {
      s.t = t_next;
      continue;
    }
    if (s.need_reinit)
      if (const PlantStatus st = s.reinit(); st != PlantStatus::ok) return st;
    if (CVodeSetStopTime(s.cvode, t_next) != CV_SUCCESS) {
      s.failed = true;
      s.message = "CVodeSetStopTime failed: " + s.cvode_message;
      return PlantStatus::solver_failure;
    }
    double t_ret = s.t;
    const int flag = CVode(s.cvode, t_next, s.y, &t_ret, CV_NORMAL);
    if (flag == CV_ROOT_RETURN) {
      s.t = t_ret;
      CVodeGetRootInfo(s.cvode, s.roots_found.data());
      // Catch before floor when both happen at once (index order).
      for (int i = 0; i < s.root_count; ++i)
        if (s.roots_found[static_cast<std::size_t>(i)] != 0) s.handle_root(i);
      continue;
    }
    if (flag == CV_ILL_INPUT && s.t != s.root_restart_t && s.cvode_message.find("cvRcheck2") != std::string::npos) {
      // "Root found at and very near t": right after a root return another root function is still zero a
      // tiny step later (two events within CVODE's root tolerance, or one that grazes zero). CVODE cannot
      // continue from there, but a restart at the same (t, y) can: its first root check makes a function
      // that is zero at the start inactive until it leaves zero. Once per instant, so a real failure still
      // fails.
      s.root_restart_t = s.t;
      s.need_reinit = true;
      continue;
    }
    if (flag < 0) {
      s.t = t_ret;
      const PlantStatus st = s.map_failure(flag);
      s.update_state();
      return st;
    }
    s.t = t_next;
  }
  release_if_due();
  s.update_state();
  return PlantStatus::ok;
}

double Plant::time_s() const noexcept { return impl_->t; }
DriveMode Plant::drive_mode() const noexcept { return impl_->mode; }
PlantStatus Plant::set_external_force(int link, const Eigen::Vector3d& point_in_link_m, const Eigen::Vector3d& force_n) {
  auto& s = *impl_;
  if (link < 0 || link > 9 || !point_in_link_m.allFinite() || !force_n.allFinite()) {
    s.message = "set_external_force: bad link or non-finite value";
    return PlantStatus::invalid_argument;
  }
  s.force_link = force_n.isZero(0.0) ? -1 : link;
  s.force_point = point_in_link_m;
  s.force = force_n;
  s.need_reinit = true;  // the right-hand side jumps
  return PlantStatus::ok;
}

PlantStatus Plant::set_payload_mass(double mass_kg) {
  auto& s = *impl_;
  if (!std::isfinite(mass_kg) || mass_kg < 0.0) {
    s.message = "set_payload_mass: the mass must be finite and >= 0";
    return PlantStatus::invalid_argument;
  }
  s.arm.set_payload_mass(mass_kg);
  s.payload_changed = true;
  s.need_reinit = true;
  return PlantStatus::ok;
}

const PlantState& Plant::state() const noexcept { return impl_->state; }
const std::vector<PlantEvent>& Plant::events() const noexcept { return impl_->events; }
const PlantStats& Plant::stats() const noexcept {
  impl_->accumulate_stats();
  return impl_->stats;
}
const std::string& Plant::message() const noexcept { return impl_->message; }
int Plant::link_sphere_count() const noexcept { return impl_->sphere_count; }

JointVector Plant::gravity_torque(const JointVector& q) const {
  JointVector g;
  impl_->arm.gravity(q, g);
  return g;
}
JointVector Plant::joint_min() const { return impl_->arm.q_min(); }
JointVector Plant::joint_max() const { return impl_->arm.q_max(); }
JointVector Plant::torque_max() const { return impl_->arm.tau_max(); }
Eigen::Vector3d Plant::tcp_position(const JointVector& q) const {
  Eigen::Vector3d p, v;
  impl_->arm.tcp(q, JointVector::Zero(), p, v);
  return p;
}

}  // namespace retro::sim
