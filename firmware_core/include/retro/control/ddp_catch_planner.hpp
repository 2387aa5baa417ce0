#pragma once
// DdpCatchPlanner: the CatchPlanner (catching_controller.hpp) built on the DDP solver (retro::ddp), the
// catch problem (catch_problem.hpp) and the RETRO adjustment (retro::adjust).
//
//   begin(q, qd, t0, belief, intercept, cold|warm)  dt = (t_intercept - t0)/T, target = the belief mean
//       at the intercept knot, hand velocity = hand_velocity_fraction * ball velocity (clamped in norm);
//       cold: zero accelerations as the initial guess (the paper's "from scratch");
//       warm: the previous plan's accelerations re-timed onto the new knots (time interpolation), so
//       that a moved intercept time stretches or shrinks the plan rather than shifting it.
//   iterate(n)        ddp::iterate, at most n backward/forward passes (the time slice)
//   export_plan(p)    the solution as a 1 kHz plan, and the adjustment's Nominal (linearisation, task
//                     points and Jacobians, target weight at the intercept knot) + sensitivity cache
//   adjust(method, posterior, ...)   RETRO paper form (paper_adjust) or sensitivity form
//                     (sensitivity_adjust) against the prior of the last export/adjust, committed with
//                     commit_adjustment (the posterior becomes the prior), applied to the plan
// Memory: everything lives in the object (about 1 MB for T = 50); construct it once (static storage or
// the heap at initialisation), never on a real-time stack.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/commit.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/adjust/paper_form.hpp"
#include "retro/adjust/sensitivity_form.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/control/catch_problem.hpp"
#include "retro/control/catching_controller.hpp"
#include "retro/control/plan.hpp"
#include "retro/ddp/settings.hpp"
#include "retro/ddp/solution.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/ddp/workspace.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::control {

template <typename S>
[[nodiscard]] inline adjust::PaperSettings<S> default_paper_settings() noexcept {
  adjust::PaperSettings<S> p;
  p.metric = adjust::ControlMetric::q_uu;
  return p;
}

template <typename S>
[[nodiscard]] inline ddp::Settings<S> default_catch_ddp_settings() noexcept {
  ddp::Settings<S> d;
  d.max_iterations = 60;
  d.stop_expected_reduction = S(1e-6);  // cost units: w_p/2 |e|^2 = 1e-6 at |e| = 10 um
  return d;
}

template <typename S>
struct PlannerSettings {
  CatchCostWeights<S> weights{};
  ddp::Settings<S> ddp = default_catch_ddp_settings<S>();
  S hand_velocity_fraction = S(0.4);  // the hand moves with the ball at this fraction of its velocity
  // m/s, cap on the wanted hand speed at the intercept: 0.1 under the Panda's 1.7 m/s Cartesian limit,
  // as close to it as allowed because most misses are balls too fast relative to the hand (the sweep
  // that compares caps: docs/howto-tuning.md). A target, not a limit: the joint limits are enforced downstream.
  S hand_speed_max_m_s = S(1.6);
  // eta, p_min, step scale, metric. The metric is Q_uu (the one-step Newton metric), not the paper's
  // R = l_uu: with R = l_uu the HJB law -R^-1 B^T dV/dx ignores the value curvature and overshoots by
  // the ratio |f_u^T V_xx f_u| / |l_uu| (tests/control checks the overshoot; docs/retro_math.md).
  adjust::PaperSettings<S> paper = default_paper_settings<S>();
  // Step control of the sensitivity form (docs/retro_math.md section 7.3): the first-order step is tried
  // at 1, 1/2, .., 2^-(steps-1) of its length on the true cost under the posterior (one rollout and one
  // forward kinematics each) and the cheapest is taken, or none if none lowers the cost. 0: the plain
  // step (why: docs/retro_math.md section 7.3).
  int adjust_line_search_steps = 6;
  // The linearisation counts as stale (linearisation_stale(), the controller then re-linearises) after a
  // step shorter than this.
  S stale_below_step = S(0.25);
};

// The hand velocity a catch plan asks for at the intercept: hand_velocity_fraction of the ball's velocity
// there, scaled down to hand_speed_max_m_s in norm. The planner's terminal target and every evaluation of
// a run's terminal cost use this one rule. A non-finite ball velocity gives a non-finite result; the
// planner then keeps its previous target.
template <typename S>
[[nodiscard]] inline Vec3<S> wanted_hand_velocity(const PlannerSettings<S>& settings, const Vec3<S>& ball_velocity) noexcept {
  Vec3<S> v = settings.hand_velocity_fraction * ball_velocity;
  const S n = v.norm();
  if (n > settings.hand_speed_max_m_s && n > S(0)) v *= settings.hand_speed_max_m_s / n;
  return v;
}

template <typename S, int T>
class DdpCatchPlanner {
 public:
  using Scalar = S;
  static constexpr int NX = CatchProblem<S>::NX;
  static constexpr int NU = CatchProblem<S>::NU;
  static constexpr int kHorizon = T;
  using Problem = CatchProblem<S>;
  using PlanT = Plan<S, NX, NU, T>;
  using BeliefT = belief::BeliefTrajectory<S, T>;

  explicit DdpCatchPlanner(const model::ArmModel<S>& model) noexcept : model_(model) {
    problem_.model = &model_;
    configure(PlannerSettings<S>{});
  }

  void configure(const PlannerSettings<S>& s) noexcept {
    settings_ = s;
    problem_.weights = s.weights;
    problem_.set_limits_from_model();
  }

  [[nodiscard]] const PlannerSettings<S>& settings() const noexcept { return settings_; }
  [[nodiscard]] const ddp::Solution<Problem, T>& solution() const noexcept { return sol_; }
  [[nodiscard]] const Problem& problem() const noexcept { return problem_; }
  [[nodiscard]] const adjust::Nominal<S, NX, NU, T>& nominal() const noexcept { return nominal_; }
  [[nodiscard]] adjust::AdjustStatus last_adjust_status() const noexcept { return last_adjust_; }
  // Step length of the last adjustment (step control; 1 for the paper form or a disabled search).
  [[nodiscard]] S last_adjust_step() const noexcept { return last_step_; }
  // True after an adjustment whose step the step control shortened (the linear model no longer
  // describes the plan) until the next export re-linearises.
  [[nodiscard]] bool linearisation_stale() const noexcept { return linearisation_stale_; }
  [[nodiscard]] ddp::SolverStatus last_solver_status() const noexcept { return sol_.status; }

  PlannerStatus begin(const Vec<S, 7>& q, const Vec<S, 7>& qd, S t0_s, const BeliefT& belief,
                      const Intercept<S>& ic, SolveKind kind) noexcept {
    if (!all_finite(q) || !all_finite(qd) || !is_finite(t0_s) || !(belief.dt_s > S(0)) || !ic.found)
      return PlannerStatus::failed;
    const S dt_new = belief.dt_s;
    problem_.dt_s = dt_new;
    problem_.target_m = belief.steps[static_cast<std::size_t>(T)].mean;
    problem_.hand_velocity_m_s = wanted_hand_velocity(ic);
    if (kind == SolveKind::warm && have_solution_) {
      // re-time the previous accelerations onto the new knots
      std::array<Vec<S, NU>, static_cast<std::size_t>(T)> us;
      for (int k = 0; k < T; ++k) {
        const S t = t0_s + (S(k) + S(0.5)) * dt_new;
        S rel = (t - sol_t0_) / sol_dt_;
        if (!is_finite(rel) || rel < S(0)) rel = S(0);
        int j = static_cast<int>(rel);
        if (j > T - 1) j = T - 1;
        us[static_cast<std::size_t>(k)] = sol_.u_bar[static_cast<std::size_t>(j)];
      }
      ddp::warm_start(sol_, us);
    } else {
      ddp::cold_start(sol_, Vec<S, NU>::Zero().eval());
    }
    Vec<S, NX> x0;
    x0.template head<7>() = q;
    x0.template tail<7>() = qd;
    const ddp::SolverStatus st = ddp::begin(problem_, settings_.ddp, work_, sol_, x0);
    prior_candidate_ = belief;
    t0_candidate_ = t0_s;
    if (st == ddp::SolverStatus::in_progress) return PlannerStatus::in_progress;
    return PlannerStatus::failed;
  }

  PlannerStatus iterate(int n) noexcept {
    const ddp::SolverStatus st = ddp::iterate(problem_, settings_.ddp, work_, sol_, n < 1 ? 1 : n);
    if (st == ddp::SolverStatus::in_progress) return PlannerStatus::in_progress;
    return ddp::has_plan(st) ? PlannerStatus::ready : PlannerStatus::failed;
  }

  bool export_plan(PlanT& plan) noexcept {
    if (!ddp::has_plan(sol_.status)) return false;
    plan.form = PlanForm::acceleration;
    plan.t0_s = t0_candidate_;
    plan.dt_s = problem_.dt_s;
    for (int k = 0; k <= T; ++k) plan.x[static_cast<std::size_t>(k)] = sol_.x_bar[static_cast<std::size_t>(k)];
    for (int k = 0; k < T; ++k) {
      const auto i = static_cast<std::size_t>(k);
      plan.u[i] = sol_.u_bar[i];
      plan.gain[i] = sol_.K[i];
    }
    plan.valid = plan_is_finite(plan);
    if (!plan.valid) return false;
    sol_t0_ = plan.t0_s;
    sol_dt_ = plan.dt_s;
    have_solution_ = true;
    prior_ = prior_candidate_;
    fill_nominal();
    return true;
  }

  PlannerStatus adjust(Method method, const BeliefT& posterior, const Intercept<S>& ic, S now_s, PlanT& plan) noexcept {
    if (!nominal_ready_ || !plan.valid) return PlannerStatus::failed;
    const std::span<const belief::Gaussian3<S>, static_cast<std::size_t>(T + 1)> prior_span(prior_.steps);
    const std::span<const belief::Gaussian3<S>, static_cast<std::size_t>(T + 1)> post_span(posterior.steps);
    constexpr auto kT = static_cast<std::size_t>(T);
    adjust::AdjustStatus st;
    if (method == Method::retro_paper) {
      st = adjust::paper_adjust(nominal_, prior_span, post_span, settings_.paper, paper_ws_, adjustment_);
    } else {
      if (!cache_.valid) {
        last_adjust_ = adjust::AdjustStatus::not_prepared;
        return PlannerStatus::failed;
      }
      // The target is the ball's position and the hand's wanted velocity at the intercept: both move.
      // The velocity term 1/2 w_v |G x - v_h|^2 (G = d(J qd)/dx at the plan's end) adds
      // g_T = -G^T w_v dv_h to the terminal gradient change.
      for (std::size_t t = 0; t <= kT; ++t) sens_ws_.d_target[t] = posterior.steps[t].mean - prior_.steps[t].mean;
      hand_velocity_next_ = ic.found ? wanted_hand_velocity(ic) : problem_.hand_velocity_m_s;
      const Vec3<S> dv = hand_velocity_next_ - problem_.hand_velocity_m_s;
      const Vec<S, NX> g_T = -(problem_.weights.velocity * (hand_velocity_jacobian_.transpose() * dv));
      st = adjust::sensitivity_adjust_displacement(nominal_, cache_, std::span<const Vec3<S>, kT + 1>(sens_ws_.d_target),
                                                   g_T, sens_ws_, adjustment_);
    }
    last_adjust_ = st;
    if (st != adjust::AdjustStatus::ok) return PlannerStatus::failed;
    // The past cannot change: the adjustment acts from the knot being executed on, with delta_x = 0
    // there (the DDP feedback law absorbs the actual deviation). Sensitivity form: delta_u = dk + K
    // delta_x along the forward sweep (its own closed loop); paper form: its open-loop delta_u.
    S rel = (now_s - plan.t0_s) / plan.dt_s;
    if (!is_finite(rel) || rel < S(0)) rel = S(0);
    int k_now = static_cast<int>(rel);
    if (k_now > T - 1) k_now = T - 1;
    for (int t = 0; t <= T; ++t) {
      const auto i = static_cast<std::size_t>(t);
      if (t <= k_now) adjustment_.delta_x[i].setZero();
      if (t < k_now && t < T) adjustment_.delta_u[i].setZero();
    }
    for (int t = k_now; t < T; ++t) {
      const auto i = static_cast<std::size_t>(t);
      if (method != Method::retro_paper) {
        adjustment_.delta_u[i] = sens_ws_.dk[i];
        adjustment_.delta_u[i].noalias() += nominal_.K[i] * adjustment_.delta_x[i];
      }
      adjustment_.delta_x[i + 1].noalias() = nominal_.f_x[i] * adjustment_.delta_x[i];
      adjustment_.delta_x[i + 1].noalias() += nominal_.f_u[i] * adjustment_.delta_u[i];
    }
    const Vec3<S> target = posterior.steps[kT].mean;
    if (method != Method::retro_paper && settings_.adjust_line_search_steps > 0) {
      // Step control: the step is first order in the target, and the hand is a nonlinear function of
      // the joints. On short throws the first plans end with the arm stretched (often not converged,
      // with a raised regularisation), where the linear step's joint motion is many times what the
      // forward kinematics turn into hand motion: a 4 cm target move sent the hand 50 cm the wrong way.
      last_step_ = S(0);
      S best_cost = plan_cost(plan, S(0), target, hand_velocity_next_);
      S alpha = S(1);
      for (int ls = 0; ls < settings_.adjust_line_search_steps; ++ls, alpha *= S(0.5)) {
        const S c = plan_cost(plan, alpha, target, hand_velocity_next_);
        if (is_finite(c) && c < best_cost) {
          best_cost = c;
          last_step_ = alpha;
        }
      }
      for (std::size_t i = 0; i <= kT; ++i) {
        adjustment_.delta_x[i] *= last_step_;
        if (i < kT) adjustment_.delta_u[i] *= last_step_;
      }
      if (last_step_ < settings_.stale_below_step) linearisation_stale_ = true;
    } else {
      last_step_ = S(1);
    }
    const std::span<belief::Gaussian3<S>, static_cast<std::size_t>(T + 1)> prior_mut(prior_.steps);
    st = adjust::commit_adjustment(nominal_, prior_mut, post_span, adjustment_);
    last_adjust_ = st;
    if (st != adjust::AdjustStatus::ok) return PlannerStatus::failed;
    // apply to the executing plan; its states follow its (exact, linear) dynamics from x[0]
    adjusted_controls(plan, S(1), plan.u);
    for (int k = 0; k < T; ++k) {
      const auto i = static_cast<std::size_t>(k);
      problem_.step(plan.x[i], plan.u[i], plan.x[i + 1]);
    }
    problem_.target_m = target;
    if (method != Method::retro_paper) problem_.hand_velocity_m_s = hand_velocity_next_;
    return PlannerStatus::ready;
  }

  [[nodiscard]] Vec<S, NX> state_of(const Vec<S, 7>& q, const Vec<S, 7>& qd, const Vec3<S>&) const noexcept {
    Vec<S, NX> x;
    x.template head<7>() = q;
    x.template tail<7>() = qd;
    return x;
  }

  // Total cost of a control sequence from x0 under a target and a wanted hand velocity: the step
  // control's trials and the host's regret. Bounded (one rollout, one forward kinematics), no allocation.
  S cost_of(const Vec<S, NX>& x0, const std::array<Vec<S, NU>, static_cast<std::size_t>(T)>& us, S dt_s, const Vec3<S>& target,
            const Vec3<S>& hand_velocity, S* control_cost = nullptr) noexcept {
    Problem p = problem_;
    p.dt_s = dt_s;
    p.target_m = target;
    p.hand_velocity_m_s = hand_velocity;
    typename Problem::Data d;
    Vec<S, NX> x = x0, xn;
    S c = S(0), cu = S(0);
    for (int k = 0; k < T; ++k) {
      c += p.running(d, x, us[static_cast<std::size_t>(k)], k, xn);
      cu += dt_s * S(0.5) * p.weights.acceleration * us[static_cast<std::size_t>(k)].squaredNorm();
      x = xn;
    }
    c += p.terminal(d, x);
    if (control_cost != nullptr) *control_cost = cu;
    return c;
  }

 private:
  // u = the plan's controls plus alpha times the current adjustment, clamped into the box. u may be
  // plan.u.
  void adjusted_controls(const PlanT& plan, S alpha, std::array<Vec<S, NU>, static_cast<std::size_t>(T)>& u) const noexcept {
    for (int k = 0; k < T; ++k) {
      const auto i = static_cast<std::size_t>(k);
      u[i] = (plan.u[i] + alpha * adjustment_.delta_u[i]).cwiseMax(-problem_.u_max).cwiseMin(problem_.u_max);
    }
  }

  // The hand velocity the plan asks for at the intercept: a fraction of the ball's, capped.
  [[nodiscard]] Vec3<S> wanted_hand_velocity(const Intercept<S>& ic) const noexcept {
    const Vec3<S> v = control::wanted_hand_velocity(settings_, ic.velocity_m_s);
    return all_finite(v) ? v : problem_.hand_velocity_m_s;
  }

  // The catch problem's cost of the plan with alpha times the current adjustment, under `target` and
  // the wanted hand velocity (cost_of on the trial controls).
  S plan_cost(const PlanT& plan, S alpha, const Vec3<S>& target, const Vec3<S>& hand_velocity) noexcept {
    adjusted_controls(plan, alpha, trial_u_);
    return cost_of(plan.x[0], trial_u_, problem_.dt_s, target, hand_velocity);
  }

  void fill_nominal() noexcept {
    nominal_ready_ = false;
    typename Problem::Data d;
    for (int k = 0; k <= T; ++k) {
      const auto i = static_cast<std::size_t>(k);
      nominal_.x_bar[i] = sol_.x_bar[i];
      Mat<S, 3, 7> J;
      const Vec<S, 7> q = sol_.x_bar[i].template head<7>();
      model::tcp_position_jacobian(model_, d.arm, q, J);
      nominal_.task_point[i] = d.arm.tcp_position;
      nominal_.task_jacobian[i].setZero();
      nominal_.task_jacobian[i].template leftCols<7>() = J;
      nominal_.target_weight[i].setZero();
    }
    nominal_.target_weight[static_cast<std::size_t>(T)].diagonal().setConstant(problem_.weights.position);
    {
      // G = d(J(q) qd)/dx at the plan's end, for the hand-velocity part of the target.
      const Vec<S, 7> q = sol_.x_bar[static_cast<std::size_t>(T)].template head<7>();
      const Vec<S, 7> qd = sol_.x_bar[static_cast<std::size_t>(T)].template tail<7>();
      Mat<S, 6, 7> J6;
      model::tcp_jacobian(model_, d.arm, q, J6);
      Mat<S, 3, 7> Jv_q;
      ddp::tcp_jacobian_times_vector_derivative(J6, qd, Jv_q);
      hand_velocity_jacobian_.template leftCols<7>() = Jv_q;
      hand_velocity_jacobian_.template rightCols<7>() = J6.template topRows<3>();
    }
    for (int k = 0; k < T; ++k) {
      const auto i = static_cast<std::size_t>(k);
      nominal_.u_bar[i] = sol_.u_bar[i];
      nominal_.f_x[i] = sol_.f_x[i];
      nominal_.f_u[i] = sol_.f_u[i];
      nominal_.K[i] = sol_.K[i];
      nominal_.Q_uu[i] = sol_.Q_uu[i];
      nominal_.l_uu[i].setZero();
      nominal_.l_uu[i].diagonal().setConstant(problem_.dt_s * problem_.weights.acceleration);
      for (int r = 0; r < NU; ++r)
        nominal_.u_free[i](r) = ((sol_.clamped[i] >> static_cast<unsigned>(r)) & 1u) != 0u ? S(0) : S(1);
    }
    nominal_.t0_s = sol_t0_;
    nominal_.dt_s = problem_.dt_s;
    ++nominal_.linearisation_revision;
    ++nominal_.plan_revision;
    nominal_ready_ = adjust::nominal_finite(nominal_);
    cache_.valid = false;
    linearisation_stale_ = false;
    if (nominal_ready_) (void)adjust::prepare_sensitivity(nominal_, cache_);
  }

  const model::ArmModel<S>& model_;
  PlannerSettings<S> settings_{};
  Problem problem_{};
  ddp::Workspace<Problem, T> work_{};
  ddp::Solution<Problem, T> sol_{};
  adjust::Nominal<S, NX, NU, T> nominal_{};
  adjust::SensitivityCache<S, NX, NU, T> cache_{};
  adjust::SensitivityWorkspace<S, NX, NU, T> sens_ws_{};
  adjust::PaperWorkspace<S, NX, NU, T> paper_ws_{};
  adjust::Adjustment<S, NX, NU, T> adjustment_{};
  std::array<Vec<S, NU>, static_cast<std::size_t>(T)> trial_u_{};  // the step control's trial controls
  S last_step_ = S(1);     // the step length the last adjustment took (0: none lowered the cost)
  bool linearisation_stale_ = false;
  Mat<S, 3, NX> hand_velocity_jacobian_ = Mat<S, 3, NX>::Zero();  // d(hand velocity)/dx at the plan's end
  Vec3<S> hand_velocity_next_ = Vec3<S>::Zero();                   // the adjustment's wanted hand velocity
  BeliefT prior_{};
  BeliefT prior_candidate_{};
  adjust::AdjustStatus last_adjust_ = adjust::AdjustStatus::ok;
  S t0_candidate_ = S(0);
  S sol_t0_ = S(0);
  S sol_dt_ = S(0.01);
  bool have_solution_ = false;
  bool nominal_ready_ = false;
};

}  // namespace retro::control
