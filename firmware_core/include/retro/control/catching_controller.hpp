#pragma once
// The catching controller: the state machine that turns camera frames and joint states into one
// admissible joint command per 1 kHz tick (docs/controller.md).
//
//   idle --(track started)--> tracking --(belief good, intercept found)--> planning
//   planning --(plan ready or plan start time reached)--> executing
//   executing --(camera frame: method reaction changed the plan)--> adjusting --(next tick)--> executing
//   executing/adjusting --(t >= t_intercept - catch_window)--> catching
//   catching --(t > t_intercept + catch_window)--> retreating --(home reached)--> finished
//   any --(fault)--> safe_stop (stays until reset())
//
// The planner is a template parameter satisfying CatchPlanner (below): the DDP solve in bounded slices,
// its warm-started iterations and the RETRO adjustments live behind it, so that this file is the
// method-independent part. At every tick the plan is sampled, the DDP feedback law is applied to the
// COMMANDED state (the reference generator; the inner law or the drive closes the loop on the measured
// state so that the two loops do not fight), the commanded joint state is integrated, limited
// (command_limits.hpp) and sent as a position or as a computed torque (joint_tracking.hpp).
//
// Real-time: every tick does bounded work: at most kMaxObservationsPerTick tracker updates, at most one
// belief prediction and one planner call (a slice of plan_iterations_per_tick DDP iterations, or one
// adjustment). Nothing allocates; no exceptions; deterministic.
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/kl_divergence.hpp"
#include "retro/control/event_log.hpp"
#include "retro/control/command_limits.hpp"
#include "retro/control/joint_request.hpp"
#include "retro/control/controller_types.hpp"
#include "retro/control/intercept.hpp"
#include "retro/control/joint_tracking.hpp"
#include "retro/control/plan.hpp"
#include "retro/control/reflexes.hpp"

namespace retro::control {

enum class PlannerStatus : std::uint8_t {
  ready = 0,    // a plan is available (export_plan)
  in_progress,  // call iterate() again
  failed,       // no usable plan (solver failure, bad input)
};

[[nodiscard]] constexpr const char* to_string(PlannerStatus s) noexcept {
  switch (s) {
    case PlannerStatus::ready: return "ready";
    case PlannerStatus::in_progress: return "in_progress";
    case PlannerStatus::failed: return "failed";
  }
  return "unknown";
}

// What kind of re-plan a begin() is.
enum class SolveKind : std::uint8_t { cold = 0, warm = 1 };

// The planner contract the controller is written against.
//   begin(q, qd, t0_s, belief, intercept, kind)   start a solve whose plan starts at t0_s in state (q, qd)
//                                                 and ends at belief.t0_s + T belief.dt_s (the intercept)
//   iterate(n)                                    at most n DDP iterations; ready / in_progress / failed
//   export_plan(plan)                             copy the current solution into the 1 kHz plan
//   adjust(method, posterior, intercept, now, plan)  RETRO: closed-form change of the exported plan for
//                                                 the posterior belief (same knots) from the knot executed
//                                                 at `now` on; ready or failed
//   state_of(q, qd, target)                       the planner's state vector for a joint state
//   linearisation_stale()                         the last adjustment found its linear model off (the
//                                                 step had to be shortened): re-linearise when possible
template <typename P>
concept CatchPlanner = requires(P& p, const Vec<typename P::Scalar, 7>& q, typename P::Scalar t,
                                const belief::BeliefTrajectory<typename P::Scalar, P::kHorizon>& b,
                                const Intercept<typename P::Scalar>& ic, SolveKind kind, int n,
                                Plan<typename P::Scalar, P::NX, P::NU, P::kHorizon>& plan, Method m) {
  { p.begin(q, q, t, b, ic, kind) } -> std::same_as<PlannerStatus>;
  { p.iterate(n) } -> std::same_as<PlannerStatus>;
  { p.export_plan(plan) } -> std::same_as<bool>;
  { p.adjust(m, b, ic, t, plan) } -> std::same_as<PlannerStatus>;
  { p.state_of(q, q, ic.point_m) } -> std::same_as<Vec<typename P::Scalar, P::NX>>;
  { p.linearisation_stale() } -> std::same_as<bool>;
};

// Counters for the summary (per throw).
struct ControllerStats {
  std::uint32_t ticks = 0;
  std::uint32_t observations = 0;      // camera frames handed in
  std::uint32_t fused = 0;             // fused by the tracker
  std::uint32_t plans = 0;             // first plans
  std::uint32_t replans = 0;           // re-solves (multi-run) or warm re-plans (MPC) swapped in
  std::uint32_t adjustments = 0;       // RETRO adjustments applied
  std::uint32_t kl_triggers = 0;       // KL > lambda events
  std::uint32_t planner_iterations = 0;// iterate() calls
  std::uint32_t limit_ticks = 0;       // ticks with an active command limit
};

template <typename Planner, typename ArmModelT, typename ArmDataT>
  requires CatchPlanner<Planner>
class CatchingController {
 public:
  using S = typename Planner::Scalar;
  static constexpr int NX = Planner::NX;
  static constexpr int NU = Planner::NU;
  static constexpr int T = Planner::kHorizon;
  using PlanT = Plan<S, NX, NU, T>;
  using BeliefT = belief::BeliefTrajectory<S, T>;
  using JV = Vec<S, 7>;

  // The planner and the model are owned by the caller (they are large; keep them static or in the
  // executor) and must outlive the controller.
  CatchingController(Planner& planner, const ArmModelT& model, ArmDataT& data) noexcept
      : planner_(planner), model_(model), data_(data) {}

  // Configure and return to idle. Returns false (and enters safe_stop with invalid_settings) when the
  // settings are unusable.
  bool configure(const ControllerSettings<S>& settings, const InterceptSettings<S>& intercept,
                 const belief::BallTrackerModel<S>& tracker) noexcept {
    settings_ = settings;
    intercept_settings_ = intercept;
    tracker_model_ = tracker;
    reset();
    if (!validate_settings(settings_)) {
      enter_fault(FaultReason::invalid_settings);
      return false;
    }
    return true;
  }

  // Back to idle (clears the track, the plan and the counters). Never fails.
  void reset() noexcept {
    state_ = ControllerState::idle;
    fault_ = FaultReason::none;
    belief::tracker_reset(tracker_);
    plan_.valid = false;
    started_ = false;
    stats_ = ControllerStats{};
    fused_since_start_ = 0;
    planning_ticks_ = 0;
    replanning_ = false;
    oracle_set_ = false;
    have_intercept_ = false;
    last_obs_s_ = S(0);
    have_obs_ = false;
    last_joint_stamp_s_ = S(0);
    joint_stamp_age_s_ = S(0);
    last_q_.setZero();
    have_last_q_ = false;
    reflexes_.reset();
    events_.clear();
  }

  // Oracle method: the true intercept (time and point from the simulator's exact ball path).
  void set_oracle_intercept(const Intercept<S>& truth) noexcept {
    oracle_ = truth;
    oracle_set_ = truth.found && all_finite(truth.point_m) && is_finite(truth.time_s);
  }

  // One control period. Always writes a finite, admissible command into `out`.
  void tick(const TickInput<S>& in, TickOutput<S>& out) noexcept {
    const ControllerState state_before = state_;
    step(in, out);
    if (state_ != state_before) events_.record(in.now_s, state_before, state_, fault_);
  }

  [[nodiscard]] ControllerState state() const noexcept { return state_; }

 private:
  // The body of tick() (tick() adds the event log around it).
  void step(const TickInput<S>& in, TickOutput<S>& out) noexcept {
    ++stats_.ticks;
    const S dt = settings_.control_period_s;
    out.interface = settings_.command_interface;
    out.limit_active = false;
    // -- first tick: the commanded state starts at the measured one
    if (!started_) {
      if (all_finite(in.q) && all_finite(in.qd)) {
        cmd_.q = in.q;
      } else {
        cmd_.q = settings_.q_home;
      }
      cmd_.qd.setZero();
      cmd_.qdd.setZero();
      // The torque rate limit ramps from the previous torque: start from the torque that holds the arm
      // where it is (gravity at the commanded pose), not from zero, which would let the arm drop for
      // the tens of milliseconds the ramp takes to reach gravity (40 ms for the shoulder at 1000 N m/s).
      tau_prev_.setZero();
      if (settings_.command_interface == CommandInterface::torque) {
        JV g;
        const JV zero = JV::Zero();
        rnea(model_, data_, cmd_.q, zero, zero, g);
        if (all_finite(g)) tau_prev_ = g.cwiseMax(-settings_.limits.tau_max).cwiseMin(settings_.limits.tau_max);
      }
      hold_q_ = cmd_.q;
      started_ = true;
      last_joint_stamp_s_ = in.joint_stamp_s;
      joint_stamp_age_s_ = S(0);
    }
    if (state_ != ControllerState::safe_stop) check_inputs(in);
    check_reflexes(in);

    // -- observations into the belief
    bool new_frame = false;
    if (state_ != ControllerState::safe_stop) {
      const int count = in.observation_count < 0
                            ? 0
                            : (in.observation_count > kMaxObservationsPerTick ? kMaxObservationsPerTick
                                                                             : in.observation_count);
      for (int i = 0; i < count; ++i) {
        ++stats_.observations;
        const auto st = belief::tracker_update(tracker_model_, tracker_, in.observations[i]);
        if (in.observations[i].valid && is_finite(in.observations[i].t_s)) {
          last_obs_s_ = in.observations[i].t_s;
          have_obs_ = true;
        }
        if (st == belief::TrackerStatus::ok || st == belief::TrackerStatus::track_started) {
          ++stats_.fused;
          ++fused_since_start_;
          new_frame = true;
        } else if (st == belief::TrackerStatus::track_lost) {
          fused_since_start_ = 0;
        }
      }
      check_ball_freshness(in);
    }

    JointRequest<S> req = JointRequest<S>::hold(cmd_.q);
    switch (state_) {
      case ControllerState::idle: {
        req = JointRequest<S>::hold(hold_q_);
        if (tracker_.state == belief::TrackState::tracking) {
          state_ = ControllerState::tracking;
          track_start_s_ = in.now_s;
        }
        break;
      }
      case ControllerState::tracking: {
        req = JointRequest<S>::hold(hold_q_);
        if (tracker_.state != belief::TrackState::tracking) break;
        if (in.now_s - track_start_s_ > settings_.give_up_after_s) {
          state_ = ControllerState::idle;
          belief::tracker_reset(tracker_);
          break;
        }
        if (fused_since_start_ < settings_.min_fused_observations && !(settings_.method == Method::oracle && oracle_set_))
          break;
        start_first_plan(in.now_s);
        break;
      }
      case ControllerState::planning: {
        req = JointRequest<S>::hold(hold_q_);
        ++planning_ticks_;
        ++stats_.planner_iterations;
        const PlannerStatus ps = planner_.iterate(settings_.plan_iterations_per_tick);
        const S t_start = next_plan_t0_;
        const bool must_start = in.now_s + dt >= t_start || planning_ticks_ >= settings_.plan_max_ticks;
        if (ps == PlannerStatus::failed) {
          enter_fault(FaultReason::solver_failure);
          break;
        }
        if (ps == PlannerStatus::ready || must_start) {
          if (!planner_.export_plan(plan_) || !plan_is_finite(plan_)) {
            enter_fault(FaultReason::solver_failure);
            break;
          }
          ++stats_.plans;
          state_ = ControllerState::executing;
        }
        break;
      }
      case ControllerState::adjusting:
        state_ = ControllerState::executing;
        [[fallthrough]];
      case ControllerState::executing:
      case ControllerState::catching: {
        if (state_ != ControllerState::catching) react(in.now_s, new_frame);
        if (state_ == ControllerState::safe_stop) break;
        if (in.now_s >= intercept_.time_s - settings_.catch_window_s) state_ = ControllerState::catching;
        if (in.now_s > intercept_.time_s + settings_.catch_window_s) {
          begin_retreat(in.now_s);
          req = retreat_request(in.now_s);
          break;
        }
        if (!follow_plan(in.now_s, req)) enter_fault(FaultReason::plan_invalid);
        break;
      }
      case ControllerState::retreating: {
        req = retreat_request(in.now_s);
        if (in.now_s >= retreat_t0_ + retreat_duration_s_ &&
            (cmd_.q - settings_.q_home).cwiseAbs().maxCoeff() < S(1e-3)) {
          state_ = ControllerState::finished;
        }
        break;
      }
      case ControllerState::finished:
        req = JointRequest<S>::hold(settings_.q_home);
        break;
      case ControllerState::safe_stop:
        break;
    }
    emit(in, req, out);
  }

 public:
  [[nodiscard]] FaultReason fault() const noexcept { return fault_; }
  [[nodiscard]] const ControllerStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const PlanT& plan() const noexcept { return plan_; }
  [[nodiscard]] const Intercept<S>& intercept() const noexcept { return intercept_; }
  [[nodiscard]] bool has_intercept() const noexcept { return have_intercept_; }
  [[nodiscard]] const belief::BallTrackerData<S>& tracker() const noexcept { return tracker_; }
  [[nodiscard]] const BeliefT& prior_belief() const noexcept { return prior_; }
  [[nodiscard]] S last_max_kl() const noexcept { return last_max_kl_; }
  [[nodiscard]] const ControllerSettings<S>& settings() const noexcept { return settings_; }
  // Every state transition with its time and fault (event_log.hpp); cleared by configure()/reset().
  [[nodiscard]] const EventLog<S>& events() const noexcept { return events_; }
  // The reflexes' peaks since configure()/reset() (the executed TCP speed, velocity fraction, ...) and
  // the collision observer's external-torque estimate.
  [[nodiscard]] const ReflexPeaks<S>& reflex_peaks() const noexcept { return reflexes_.peaks(); }
  [[nodiscard]] const JV& external_torque() const noexcept { return reflexes_.external_torque(); }
  [[nodiscard]] int reflex_joint() const noexcept { return reflexes_.tripped_joint(); }

 private:
  void enter_fault(FaultReason r) noexcept {
    if (state_ == ControllerState::safe_stop) return;
    state_ = ControllerState::safe_stop;
    fault_ = r;
  }

  void check_inputs(const TickInput<S>& in) noexcept {
    if (!all_finite(in.q) || !all_finite(in.qd) || !is_finite(in.now_s) || !is_finite(in.joint_stamp_s)) {
      enter_fault(FaultReason::non_finite_joint_state);
      return;
    }
    if (in.arm_fault) {
      enter_fault(FaultReason::arm_fault);
      return;
    }
    if (!in.joint_ok) {
      enter_fault(FaultReason::stale_joint_state);
      return;
    }
    if (in.joint_stamp_s > last_joint_stamp_s_) {
      // A fresh sample: it must be reachable from the last one at the arm's speed (an encoder jump is not).
      if (have_last_q_) {
        const S bound = settings_.joint_jump_rad + settings_.max_joint_speed_rad_s * (in.joint_stamp_s - last_joint_stamp_s_);
        if ((in.q - last_q_).cwiseAbs().maxCoeff() > bound) {
          enter_fault(FaultReason::joint_state_jump);
          return;
        }
      }
      last_q_ = in.q;
      have_last_q_ = true;
      last_joint_stamp_s_ = in.joint_stamp_s;
      joint_stamp_age_s_ = S(0);
    } else {
      joint_stamp_age_s_ += settings_.control_period_s;
      if (joint_stamp_age_s_ > settings_.joint_stale_s) enter_fault(FaultReason::stale_joint_state);
    }
  }

  // The reflexes on the measured state (reflexes.hpp), against the command the arm was following (the
  // previous tick's commanded position). They run in every state for the peaks; a trip is a safe stop.
  // They only read: no trip, no change to any command.
  void check_reflexes(const TickInput<S>& in) noexcept {
    ReflexInput<S> ri;
    ri.q = in.q;
    ri.qd = in.qd;
    ri.tau = in.tau;
    ri.tau_valid = in.tau_valid;
    ri.q_cmd = cmd_.q;
    const Reflex r = reflexes_.check(model_, settings_.limits, settings_.reflexes, settings_.control_period_s, ri);
    if (state_ == ControllerState::safe_stop) return;
    switch (r) {
      case Reflex::none: return;
      case Reflex::joint_position: enter_fault(FaultReason::joint_position_limit); return;
      case Reflex::joint_velocity: enter_fault(FaultReason::joint_velocity_limit); return;
      case Reflex::joint_torque: enter_fault(FaultReason::joint_torque_limit); return;
      case Reflex::tracking_error: enter_fault(FaultReason::tracking_error); return;
      case Reflex::tcp_speed: enter_fault(FaultReason::tcp_speed_limit); return;
      case Reflex::elbow_speed: enter_fault(FaultReason::elbow_speed_limit); return;
      case Reflex::collision: enter_fault(FaultReason::collision); return;
    }
  }

  // The ball matters while planning and executing before the catch window.
  void check_ball_freshness(const TickInput<S>& in) noexcept {
    const bool matters = state_ == ControllerState::planning || state_ == ControllerState::executing ||
                         state_ == ControllerState::adjusting;
    if (!matters) return;
    if (have_intercept_ && in.now_s >= intercept_.time_s - settings_.catch_window_s - settings_.ball_stale_s)
      return;  // the hand may occlude the ball near the catch: the plan is committed by now
    if (in.ball_sensor_error || (have_obs_ && in.now_s - last_obs_s_ > settings_.ball_stale_s))
      enter_fault(FaultReason::stale_ball_sensor);
  }

  // Predict the belief on the knots t0 + k (t_intercept - t0)/T.
  [[nodiscard]] bool predict(S t0_s, S t_end_s, BeliefT& out) noexcept {
    const S dt_plan = (t_end_s - t0_s) / S(T);
    if (!(dt_plan > S(0))) return false;
    return belief::predict_belief(tracker_model_, tracker_, t0_s, dt_plan, out) == belief::PredictionStatus::ok;
  }

  void start_first_plan(S now_s) noexcept {
    Intercept<S> ic;
    if (settings_.method == Method::oracle && oracle_set_) {
      ic = oracle_;
    } else {
      const Vec3<S> p = tracker_.x.template head<3>();
      const Vec3<S> v = tracker_.x.template tail<3>();
      ic = choose_intercept(intercept_settings_, tracker_model_.ball, p, v, tracker_.t_s, now_s);
    }
    if (!ic.found) return;  // keep tracking; the ball may still come into reach
    const S lead = settings_.control_period_s * S(settings_.plan_max_ticks);
    const S t0 = now_s + lead;
    if (ic.time_s - t0 < settings_.min_horizon_s) return;
    BeliefT b;
    if (!predict(t0, ic.time_s, b)) return;
    if (settings_.method == Method::oracle) {
      // the oracle plans on the truth: a belief whose means are the true point (covariances kept)
      for (auto& g : b.steps) g.mean = ic.point_m;
    }
    intercept_ = ic;
    have_intercept_ = true;
    prior_ = b;
    next_plan_t0_ = t0;
    planning_ticks_ = 0;
    const PlannerStatus ps = planner_.begin(hold_q_, JV::Zero(), t0, b, ic, SolveKind::cold);
    if (ps == PlannerStatus::failed) {
      enter_fault(FaultReason::solver_failure);
      return;
    }
    state_ = ControllerState::planning;
  }

  // The method-specific reaction while executing (bounded: one planner call per tick).
  void react(S now_s, bool new_frame) noexcept {
    const S dt = settings_.control_period_s;
    if (replanning_) {
      ++stats_.planner_iterations;
      // A warm re-plan (MPC, RETRO's re-linearisation) takes one iteration per tick up to its budget.
      const bool warm = replan_kind_ == SolveKind::warm;
      const PlannerStatus ps = planner_.iterate(warm ? 1 : settings_.plan_iterations_per_tick);
      ++replan_ticks_;
      const bool budget_done = warm && replan_ticks_ >= settings_.warm_iterations;
      if (ps == PlannerStatus::failed) {
        replanning_ = false;  // keep executing the previous plan; a failed re-plan is not a fault
      } else if (ps == PlannerStatus::ready || budget_done || now_s + dt >= replan_t0_ ||
                 replan_ticks_ >= settings_.plan_max_ticks) {
        PlanT candidate;
        if (planner_.export_plan(candidate) && plan_is_finite(candidate) && now_s + dt <= candidate.end_s()) {
          plan_ = candidate;
          prior_ = replan_belief_;
          intercept_ = replan_intercept_;
          ++stats_.replans;
          state_ = ControllerState::adjusting;
        }
        replanning_ = false;
      }
      return;
    }
    if (!new_frame || settings_.method == Method::oracle) return;
    if (tracker_.state != belief::TrackState::tracking) return;
    // The intercept time is kept; its point follows the posterior at that time.
    const Vec3<S> p = tracker_.x.template head<3>();
    const Vec3<S> v = tracker_.x.template tail<3>();
    Intercept<S> ic = predict_at(tracker_model_.ball, p, v, tracker_.t_s, intercept_.time_s);
    if (!ic.found) return;
    const S remaining = intercept_.time_s - now_s;
    if (remaining < settings_.min_horizon_s) return;
    BeliefT posterior;
    if (!predict(plan_.t0_s, intercept_.time_s, posterior)) return;
    last_max_kl_ = max_kl(posterior);
    const bool triggered = last_max_kl_ > settings_.kl_threshold;
    if (triggered) ++stats_.kl_triggers;
    switch (settings_.method) {
      case Method::oracle:
        return;
      case Method::retro_paper:
      case Method::retro_sensitivity: {
        if (!triggered) return;
        const PlannerStatus ps = planner_.adjust(settings_.method, posterior, ic, now_s, plan_);
        if (ps == PlannerStatus::ready && plan_is_finite(plan_)) {
          ++stats_.adjustments;
          prior_ = posterior;  // the posterior becomes the next prior
          intercept_ = ic;
          state_ = ControllerState::adjusting;
          // The first-order model was off (the step control shortened the step): re-linearise by a
          // warm re-plan, as MPC does every frame, but only then. It starts from the adjusted plan's
          // state at its t0 and takes the last DDP solution, re-timed, as its initial controls.
          if (settings_.retro_relinearise && planner_.linearisation_stale()) start_replan(now_s, ic, SolveKind::warm);
        } else if (ps == PlannerStatus::failed && !plan_is_finite(plan_)) {
          enter_fault(FaultReason::plan_invalid);
        }
        return;
      }
      case Method::multi_run_ddp:
      case Method::warm_start_mpc: {
        if (settings_.method == Method::multi_run_ddp && !triggered) return;
        start_replan(now_s, ic, settings_.method == Method::warm_start_mpc ? SolveKind::warm : SolveKind::cold);
        return;
      }
    }
  }

  // A new solve from the commanded state a few ticks ahead (its plan starts there and replaces the
  // executing one when it is ready, in react()): warm (the previous solution re-timed as the initial
  // guess, warm_iterations iterations) or cold (plan_max_ticks ticks at most). No failure mode: when
  // the horizon left is too short or the solve cannot begin, the executing plan stays.
  void start_replan(S now_s, const Intercept<S>& ic, SolveKind kind) noexcept {
    const S dt = settings_.control_period_s;
    const int lead_ticks = kind == SolveKind::warm ? settings_.warm_iterations + 1 : settings_.plan_max_ticks;
    const S t0 = now_s + dt * S(lead_ticks);
    if (intercept_.time_s - t0 < settings_.min_horizon_s) return;
    PlanSample<S, NX, NU> s0;
    if (!sample_plan(plan_, t0, s0)) return;
    if (!predict(t0, intercept_.time_s, replan_belief_)) return;
    replan_intercept_ = ic;
    replan_t0_ = t0;
    replan_ticks_ = 0;
    replan_kind_ = kind;
    const PlannerStatus ps = planner_.begin(s0.q_ref, s0.qd_ref, t0, replan_belief_, ic, kind);
    replanning_ = ps != PlannerStatus::failed;
  }

  [[nodiscard]] S max_kl(const BeliefT& posterior) const noexcept {
    S best = S(0);
    for (int k = 0; k <= T; ++k) {
      const auto i = static_cast<std::size_t>(k);
      const S v = belief_kl(posterior.steps[i], prior_.steps[i]);
      if (v > best) best = v;
    }
    return best;
  }

  // KL(post || prior) from the belief module (one implementation for the controller and the adjustment);
  // a non-finite result (which the belief module reports through its status) counts as no shift.
  [[nodiscard]] static S belief_kl(const belief::Gaussian3<S>& post, const belief::Gaussian3<S>& prior) noexcept {
    belief::KlStatus st = belief::KlStatus::ok;
    const S kl = belief::kl_divergence(post, prior, st);
    return is_finite(kl) && kl > S(0) ? kl : S(0);
  }

  // Sample the plan at now_s (the time the commanded state cmd_ belongs to) and apply the DDP feedback
  // law to the commanded state: the joint request of this tick (joint_request.hpp).
  [[nodiscard]] bool follow_plan(S now_s, JointRequest<S>& req) noexcept {
    PlanSample<S, NX, NU> s;
    if (!sample_plan(plan_, now_s, s)) return false;
    if (s.phase == PlanPhase::before_start) {
      req = JointRequest<S>::hold(s.q_ref);
      return all_finite(s.q_ref);
    }
    if (s.phase == PlanPhase::after_end) {
      // brake to standstill, damped (the speed decays at the reference bandwidth, 2w), at most at half
      // the acceleration limit: a deadbeat -qd/dt would overshoot zero speed under the jerk limit and
      // chatter around it, and under the torque interface that chatter met the torque rate limit
      JV a;
      for (int i = 0; i < 7; ++i) {
        const S a_max = S(0.5) * settings_.limits.qdd_max(i);
        const S a_stop = -S(2) * settings_.reference_bandwidth_rad_s * cmd_.qd(i);
        a(i) = a_stop > a_max ? a_max : (a_stop < -a_max ? -a_max : a_stop);
      }
      req = JointRequest<S>::acceleration(a);
      return all_finite(a);
    }
    Vec<S, NX> x_cmd = planner_.state_of(cmd_.q, cmd_.qd, Vec3<S>::Zero());
    if constexpr (NX == 13) x_cmd.template segment<3>(10) = s.x_ref.template segment<3>(10);
    Vec<S, NU> u;
    if (!apply_feedback(s, x_cmd, u)) u = s.u_ff;
    if (plan_.form == PlanForm::acceleration) {
      // the feedback law already closes the loop on the commanded state: ask for its acceleration
      req = JointRequest<S>::acceleration(u.template head<7>());
    } else if (plan_.form == PlanForm::velocity) {
      // u is the joint velocity (its feedback closes the position loop): track that velocity
      req = JointRequest<S>::reference(cmd_.q, u.template head<7>(), JV::Zero());
    } else {
      // torque plans: follow the planned joint path
      req = JointRequest<S>::reference(s.q_ref, s.qd_ref, JV::Zero());
    }
    return all_finite(req.q) && all_finite(req.qd) && all_finite(req.qdd);
  }

  // The retreat quintic's position, velocity and acceleration at now_s (clamped to its ends).
  [[nodiscard]] JointRequest<S> retreat_request(S now_s) const noexcept {
    const S D = retreat_duration_s_;
    const S f_raw = (now_s - retreat_t0_) / D;
    const S f = f_raw < S(0) ? S(0) : (f_raw > S(1) ? S(1) : f_raw);
    JointRequest<S> r;  // kind track
    retreat_at(f, D, r.q, r.qd, r.qdd);
    return r;
  }

  // The retreat quintic (coefficients retreat_c_, duration D) at f in [0, 1] (Horner): q, qd, qdd.
  void retreat_at(S f, S D, JV& q, JV& qd, JV& qdd) const noexcept {
    const auto& c = retreat_c_;
    q = c[0] + f * (c[1] + f * (c[2] + f * (c[3] + f * (c[4] + f * c[5]))));
    qd = (c[1] + f * (S(2) * c[2] + f * (S(3) * c[3] + f * (S(4) * c[4] + f * (S(5) * c[5]))))) / D;
    qdd = (S(2) * c[2] + f * (S(6) * c[3] + f * (S(12) * c[4] + f * (S(20) * c[5])))) / (D * D);
  }

  // The retreat: a quintic to q_home that starts with the commanded position, velocity and acceleration
  // (so the limiter never has to bend the reference at the start: a jump in the reference velocity
  // makes the jerk-limited command hunt, and in torque mode that hunting drives the inner law into the
  // torque rate limit and a growing oscillation) and ends at rest. Its duration is stretched so that a minimum-jerk move of the
  // same distance d stays inside 90 % of the limits: peaks 1.875 d/D (speed), 5.7735 d/D^2
  // (acceleration), 60 d/D^3 (jerk).
  void begin_retreat(S now_s) noexcept {
    state_ = ControllerState::retreating;
    retreat_t0_ = now_s;
    const S f = S(0.9);
    S duration = settings_.retreat_duration_s;
    for (int i = 0; i < 7; ++i) {
      const S d = std::abs(settings_.q_home(i) - cmd_.q(i)) + std::abs(cmd_.qd(i)) * settings_.retreat_duration_s;
      const S by_speed = S(1.875) * d / (f * settings_.limits.qd_max(i));
      const S by_accel = std::sqrt(S(5.7735) * d / (f * settings_.limits.qdd_max(i)));
      const S by_jerk = std::cbrt(S(60) * d / (f * settings_.limits.jerk_max(i)));
      if (by_speed > duration) duration = by_speed;
      if (by_accel > duration) duration = by_accel;
      if (by_jerk > duration) duration = by_jerk;
    }
    S D = is_finite(duration) ? duration : settings_.retreat_duration_s;
    // The start velocity and acceleration can still push the quintic over a limit: check it on 32
    // samples and stretch by 20 % until it is inside (at most 12 times, i.e. x8.9), so that the limiter
    // passes the reference through instead of chasing it (bang-bang hunting at the acceleration limit).
    set_retreat_coefficients(D);
    for (int k = 0; k < 12 && !retreat_within_limits(D); ++k) {
      D *= S(1.2);
      set_retreat_coefficients(D);
    }
    retreat_duration_s_ = D;
  }

  // q(f) = c0 + c1 f + ... + c5 f^5 on f = (t - t0) / D with q(0) = q0, q'(0) = v0 D, q''(0) = a0 D^2,
  // q(1) = q_home, q'(1) = q''(1) = 0 (q0, v0, a0: the commanded state).
  void set_retreat_coefficients(S D) noexcept {
    const JV h = settings_.q_home - cmd_.q;
    const JV v = cmd_.qd * D;
    const JV a = cmd_.qdd * (D * D);
    retreat_c_[0] = cmd_.q;
    retreat_c_[1] = v;
    retreat_c_[2] = S(0.5) * a;
    retreat_c_[3] = S(10) * h - S(6) * v - S(1.5) * a;
    retreat_c_[4] = S(-15) * h + S(8) * v + S(1.5) * a;
    retreat_c_[5] = S(6) * h - S(3) * v - S(0.5) * a;
  }

  // Speed within 95 % of qd_max, acceleration and jerk within the limits, on f = 1/32 .. 1.
  [[nodiscard]] bool retreat_within_limits(S D) const noexcept {
    const auto& c = retreat_c_;
    const auto& lim = settings_.limits;
    for (int k = 1; k <= 32; ++k) {
      const S f = S(k) / S(32);
      JV q, v, a;
      retreat_at(f, D, q, v, a);
      const JV j = (S(6) * c[3] + f * (S(24) * c[4] + f * (S(60) * c[5]))) / (D * D * D);
      for (int i = 0; i < 7; ++i) {
        if (std::abs(v(i)) > S(0.95) * lim.qd_max(i) || std::abs(a(i)) > lim.qdd_max(i) ||
            std::abs(j(i)) > lim.jerk_max(i))
          return false;
      }
    }
    return true;
  }

  // Limit the request, run the inner law, write the output.
  void emit(const TickInput<S>& in, const JointRequest<S>& req, TickOutput<S>& out) noexcept {
    const S dt = settings_.control_period_s;
    JV q_out;
    // safe stop: decelerate to standstill, damped, under the limits (the braking of a NaN request)
    const bool stopping = state_ == ControllerState::safe_stop;
    JV a = stopping ? JV(-cmd_.qd / S(kBrakeTimeConstant_s))
                    : requested_acceleration(req, settings_.limits, cmd_, settings_.reference_bandwidth_rad_s);
    out.request_quick_stop = stopping;
    if (settings_.command_interface == CommandInterface::torque && settings_.torque_rate_jerk_share > S(0)) {
      // The inner law needs about M(q) x (the change of the commanded acceleration) / dt of torque rate;
      // a command that asks for more than the torque rate limit allows cannot be followed: the torque
      // lags, and under the PD the lag grew into an oscillation (a runaway, docs/controller.md). So the
      // change is scaled to torque_rate_jerk_share of dtau_max, the rest left to the feedback terms.
      Mat<S, 7, 7> m;
      if (crba(model_, data_, cmd_.q, m) == model::ModelStatus::ok)
        (void)scale_for_torque_rate(m, JV(settings_.torque_rate_jerk_share * settings_.limits.dtau_max), dt, cmd_.qdd, a);
    }
    const CommandLimitStatus ls = clamp_acceleration_command(settings_.limits, dt, a, cmd_, q_out);
    if (ls == CommandLimitStatus::clamped) {
      out.limit_active = true;
      ++stats_.limit_ticks;
    }
    out.q_cmd = cmd_.q;
    out.qd_cmd = cmd_.qd;
    if (settings_.command_interface == CommandInterface::position) {
      out.value = q_out;
    } else {
      JV tau;
      const TrackingStatus ts = all_finite(in.q) && all_finite(in.qd)
                                    ? computed_torque(model_, data_, settings_.tracking, cmd_.q, cmd_.qd, cmd_.qdd,
                                                      in.q, in.qd, tau)
                                    : TrackingStatus::non_finite_input;
      if (ts != TrackingStatus::ok) {
        tau = tau_prev_;  // ramp from the previous torque (the limits keep it admissible)
        enter_fault(FaultReason::tracking_law_failure);
        out.request_quick_stop = true;
      }
      JV tau_out;
      clamp_torque_command(settings_.limits, dt, tau, tau_prev_, tau_out);
      out.value = tau_out;
    }
    out.state = state_;
    out.fault = fault_;
    out.finished = state_ == ControllerState::finished;
  }

  Planner& planner_;
  const ArmModelT& model_;
  ArmDataT& data_;
  ControllerSettings<S> settings_{};
  InterceptSettings<S> intercept_settings_{};
  belief::BallTrackerModel<S> tracker_model_{};
  belief::BallTrackerData<S> tracker_{};

  ControllerState state_ = ControllerState::idle;
  FaultReason fault_ = FaultReason::none;
  ControllerStats stats_{};
  EventLog<S> events_{};
  ReflexMonitor<S, ArmModelT, ArmDataT> reflexes_{};
  JV last_q_ = JV::Zero();    // the last fresh joint sample (encoder plausibility)
  bool have_last_q_ = false;
  PlanT plan_{};
  BeliefT prior_{};
  BeliefT replan_belief_{};
  Intercept<S> intercept_{};
  Intercept<S> replan_intercept_{};
  Intercept<S> oracle_{};
  CommandState<S> cmd_{};
  JV tau_prev_ = JV::Zero();
  JV hold_q_ = JV::Zero();
  JV retreat_c_[6] = {JV::Zero(), JV::Zero(), JV::Zero(), JV::Zero(), JV::Zero(), JV::Zero()};  // retreat quintic
  S retreat_t0_ = S(0);
  S retreat_duration_s_ = S(1);  // this retreat's duration (begin_retreat)
  S track_start_s_ = S(0);
  S next_plan_t0_ = S(0);
  S replan_t0_ = S(0);
  S last_obs_s_ = S(0);
  S last_joint_stamp_s_ = S(0);
  S joint_stamp_age_s_ = S(0);
  S last_max_kl_ = S(0);
  int fused_since_start_ = 0;
  int planning_ticks_ = 0;
  int replan_ticks_ = 0;
  SolveKind replan_kind_ = SolveKind::cold;
  bool started_ = false;
  bool replanning_ = false;
  bool oracle_set_ = false;
  bool have_intercept_ = false;
  bool have_obs_ = false;
};

}  // namespace retro::control
