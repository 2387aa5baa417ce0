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
      : inner_(inner), c_(c), runner_(runner), world_(world), cfg_(cfg), trace_(trace) {
    m_.tick_us.reserve(static_cast<std::size_t>(cfg.duration_s / cfg.controller.control_period_s) + 16);
  }

  hal::TickOutcome tick(hal::Nanoseconds now) noexcept override {
    const auto outcome = inner_.tick(now);
    const double us = static_cast<double>(inner_.last_compute_ns()) * 1e-3;
    m_.tick_us.push_back(us);
    const sim::PlantState& ps = runner_.plant().state();
    const double t = hal::to_seconds(now);
    const auto& out = inner_.last_output();
    // control effort: commanded acceleration from successive commanded velocities
    if (have_prev_) {
      const double dt = cfg_.controller.control_period_s;
      const Eigen::Matrix<double, 7, 1> qdd = (out.qd_cmd - prev_qd_cmd_) / dt;
      if (c_.has_intercept() && t <= c_.intercept().time_s)
        m_.control_cost += dt * 0.5 * cfg_.planner.weights.acceleration * qdd.squaredNorm();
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
      if (dmin < m_.miss_m) {
        m_.miss_m = dmin;
        m_.relative_speed_mps = v_rel.norm();
      }
      last_d_ = d;
      last_v_rel_ = v_rel;
      was_flying_ = true;
    } else if (ps.ball_phase == sim::BallPhase::caught && was_flying_) {
      // Caught at the entry of the catch sphere: report the closest approach the ball's path (linear over
      // at most 20 ms from the last flying tick) makes, so the miss distance measures the aim, not the radius.
      const double vv = last_v_rel_.squaredNorm();
      const double tau = vv > 0.0 ? std::clamp(-last_d_.dot(last_v_rel_) / vv, 0.0, 0.02) : 0.0;
      m_.miss_m = std::min(m_.miss_m, (last_d_ + tau * last_v_rel_).norm());
      was_flying_ = false;
    }
    // terminal cost at the controller's intercept time, on the measured state, against the truth
    if (c_.has_intercept() && !terminal_done_ && t >= c_.intercept().time_s) {
      terminal_done_ = true;
      Eigen::Matrix<double, 3, 7> J;
      model::tcp_position_jacobian(world_.arm, world_.data, ps.q, J);
      const Eigen::Vector3d e = world_.data.tcp_position - ps.ball_position_m;
      const Eigen::Vector3d ev = J * ps.qd - control::wanted_hand_velocity(cfg_.planner, ps.ball_velocity_mps);
      m_.terminal_cost = 0.5 * cfg_.planner.weights.position * e.squaredNorm() +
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
        r.intercept_cov = c_.prior_belief()[T].covariance;
      }
      r.max_kl = c_.last_max_kl();
      // the plan's predicted hand path, on the ticks where the plan in force changed
      const auto& plan = c_.plan();
      if (plan.valid && (plan.t0_s != plan_t0_ || plan.dt_s != plan_dt_ || plan.x.back() != plan_end_)) {
        plan_t0_ = plan.t0_s;
        plan_dt_ = plan.dt_s;
        plan_end_ = plan.x.back();
        for (const auto& x : plan.x) {
          const Eigen::Matrix<double, 7, 1> qk = x.template head<7>();
          (void)model::forward_kinematics(world_.arm, world_.data, qk);
          r.plan_tcp.push_back(world_.data.tcp_position);
        }
      }
      trace_->push_back(std::move(r));
    }
    return outcome;
  }
  void on_abort() noexcept override { inner_.on_abort(); }

  // What the run measured, read once it is over.
  struct Measured {
    std::vector<double> tick_us;                             // controller compute time of each tick, us
    double miss_m = std::numeric_limits<double>::infinity();  // closest TCP-to-ball approach in flight
    double relative_speed_mps = 0;                            // ball speed relative to the TCP there
    double control_cost = 0;                                  // running acceleration cost up to the intercept
    double terminal_cost = 0;                                 // terminal cost at the intercept time
  };
  [[nodiscard]] const Measured& measured() const noexcept { return m_; }

 private:
  Measured m_;
  bool terminal_done_ = false;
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
  // the plan last recorded in the trace (its start, spacing and final state identify it)
  double plan_t0_ = -1;
  double plan_dt_ = -1;
  typename Controller<T>::PlanT::X plan_end_ = Controller<T>::PlanT::X::Zero();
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
  const auto& measured = inst.measured();
  s.miss_distance_m = std::isfinite(measured.miss_m) ? measured.miss_m : -1.0;
  s.relative_speed_mps = measured.relative_speed_mps;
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
  if (!measured.tick_us.empty()) {
    std::vector<double> v = measured.tick_us;
    std::sort(v.begin(), v.end());
    s.tick_us_median = v[v.size() / 2];
    s.tick_us_max = v.back();
    for (double x : v) s.compute_ms_total += x * 1e-3;
  }
  s.control_cost = measured.control_cost;
  s.cost = measured.control_cost + measured.terminal_cost;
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

}  // namespace retro::tools
