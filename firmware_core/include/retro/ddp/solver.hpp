#pragma once
// Fixed-horizon, control-limited DDP / iLQR (Tassa, Mansard, Todorov 2014; Crocoddyl's box-DDP).
//
//   Settings<S> settings;  Workspace<P, T> work;  Solution<P, T> sol;      (no allocation anywhere)
//   cold_start(sol, u0);                        // or warm_start(sol, us) / shift(sol, k) on the last plan
//   SolverStatus s = solve(problem, settings, work, sol, x0);
// or in bounded slices (e.g. spread over 1 kHz ticks):
//   begin(problem, settings, work, sol, x0);    // rollout + derivatives, status in_progress
//   while (iterate(problem, settings, work, sol, 1) == SolverStatus::in_progress) { /* next tick */ }
//
// One iteration: backward pass at the nominal (LM-regularised Q_uu, projected-Newton box QP, clamped
// rows removed from K; on failure the regularisation grows and the pass is retried), stopping test
// (|d1 + d2/2| < stop_expected_reduction or gradient_norm < stop_gradient -> converged; accepted steps
// == max_iterations -> iteration_budget), then the forward pass with backtracking (a = 2^-k, accepted
// when actual > acceptance_ratio * expected reduction and the cost strictly decreased), then the
// derivatives at the accepted nominal. Every exit leaves the Solution's terms consistent with its nominal.
#include <cmath>
#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/ddp/box_qp.hpp"
#include "retro/ddp/kernels.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/ddp/settings.hpp"
#include "retro/ddp/solution.hpp"
#include "retro/ddp/status.hpp"
#include "retro/ddp/workspace.hpp"

namespace retro::ddp {

namespace detail {
inline constexpr std::size_t idx(int t) noexcept { return static_cast<std::size_t>(t); }
}  // namespace detail

// ---- initial guesses -------------------------------------------------------------------------------

// Every control of the nominal set to u (e.g. the gravity torque at the start). No failure mode; a
// non-finite u is caught by begin() (non_finite_input).
template <Problem P, int T>
inline void cold_start(Solution<P, T>& sol, const ControlOf<P>& u) noexcept {
  for (auto& ut : sol.u_bar) ut = u;
}

// The nominal controls set to us (a previous plan). No failure mode (checked by begin()).
template <Problem P, int T>
inline void warm_start(Solution<P, T>& sol, const std::type_identity_t<std::array<ControlOf<P>, T>>& us) noexcept {
  sol.u_bar = us;
}

// Receding horizon: drops the first k stages of the nominal (controls, states, gains) and repeats the
// last stage k times at the end. k <= 0 does nothing; k >= T fills everything with the last stage.
template <Problem P, int T>
inline void shift(Solution<P, T>& sol, int k) noexcept {
  if (k <= 0) return;
  if (k > T) k = T;
  for (int t = 0; t < T; ++t) {
    const int src = (t + k < T) ? t + k : T - 1;
    sol.u_bar[detail::idx(t)] = sol.u_bar[detail::idx(src)];
    sol.k[detail::idx(t)] = sol.k[detail::idx(src)];
    sol.K[detail::idx(t)] = sol.K[detail::idx(src)];
  }
  for (int t = 0; t <= T; ++t) {
    const int src = (t + k <= T) ? t + k : T;
    sol.x_bar[detail::idx(t)] = sol.x_bar[detail::idx(src)];
  }
}

// The feedback law clamped into the problem's control box at stage t. No failure mode.
template <Problem P, int T>
[[nodiscard]] inline ControlOf<P> feedback_control(const P& problem, const Solution<P, T>& sol, int t,
                                                   const StateOf<P>& x) noexcept {
  ControlOf<P> lo;
  ControlOf<P> hi;
  const int s = t < 0 ? 0 : (t >= T ? T - 1 : t);
  problem.control_bounds(s, lo, hi);
  return sol.feedback_law(s, x).cwiseMax(lo).cwiseMin(hi);
}

// ---- the phases (public so that benchmarks can time them separately) --------------------------------

// Cost of the controls `us` rolled out from work.x0 into `xs` (controls assumed inside the box).
template <Problem P, int T>
inline typename P::Scalar rollout(const P& problem, Workspace<P, T>& work,
                                  const std::type_identity_t<std::array<ControlOf<P>, T>>& us,
                                  std::type_identity_t<std::array<StateOf<P>, T + 1>>& xs) noexcept {
  using S = typename P::Scalar;
  xs[0] = work.x0;
  S cost = S(0);
  for (int t = 0; t < T; ++t)
    cost += problem.running(work.data, xs[detail::idx(t)], us[detail::idx(t)], t, xs[detail::idx(t + 1)]);
  cost += problem.terminal(work.data, xs[detail::idx(T)]);
  return cost;
}

// Dynamics and cost derivatives at the nominal (into sol.f_x, sol.f_u and the workspace).
template <Problem P, int T>
inline void compute_derivatives(const P& problem, Workspace<P, T>& work, Solution<P, T>& sol) noexcept {
  for (int t = 0; t < T; ++t) {
    const auto i = detail::idx(t);
    RunningDerivatives<typename P::Scalar, P::NX, P::NU> d{sol.f_x[i], sol.f_u[i], work.l_x[i], work.l_u[i],
                                                           work.l_xx[i], work.l_uu[i], work.l_ux[i]};
    (void)problem.running_derivatives(work.data, sol.x_bar[i], sol.u_bar[i], t, d);
  }
  (void)problem.terminal_derivatives(work.data, sol.x_bar[detail::idx(T)], work.l_x[detail::idx(T)],
                                     work.l_xx[detail::idx(T)]);
}

// One backward pass at the regularisation work.regularisation. Returns false (and leaves the gains
// partially written) when Q_uu + reg I, or the box QP's free Hessian, is not positive definite or a
// non-finite term appears; the caller then increases the regularisation.
//
// Per stage (V = V_xx[t+1], symmetric: l_xx[T] is the problem's, every other V_xx is mirrored from its
// lower triangle, so bit-symmetric; every product is a column-major "X * Y" kernel, kernels.hpp):
//   f_x', f_u' (transposes), Q_x = l_x + f_x' V_x, Q_u = l_u + f_u' V_x
//   AtV = f_x' V, VB = V f_u               (the only products with V, each computed once)
//   Q_xu = l_ux' + AtV f_u,  Q_uu = l_uu + f_u' VB  (Q_xu = Q_ux' is kept transposed so that the gains'
//   solve runs down its 14-row columns)
//   H = Q_uu + mu I = L D L' (in place; a failed pivot also rejects non-finite entries).
//   k = -H^-1 Q_u and K' = -Q_xu H^-1 in one pair of triangular sweeps.
//   Box: when the unconstrained step k lies inside [u_lower - u_bar, u_upper - u_bar] it is the box
//   QP's minimiser (H positive definite, convex QP) and nothing is clamped, so the box QP is skipped and
//   the step is bit-identical to the unbounded path; otherwise the projected-Newton box QP (warm-started
//   from the previous k) gives k, the clamped set and the masked factor, and K' = -Z H_ff^-1 is solved
//   again with Z = Q_xu, clamped columns zeroed (the masked factor is the identity there, so the
//   clamped columns of K' come out exactly zero).
//   V_x = Q_x + K'(Q_uu k + Q_u) + Q_xu k
//   V_xx = Q_xx + (K' Q_uu + 2 Q_xu) K = Q_xx + K'Q_uu K + K'Q_ux + Q_ux'K  (unregularised Q_uu, exact for
//   clamped gains too), lower triangle only, with Q_xx = l_xx + AtV f_x accumulated in the same pass
//   (never stored), then mirrored.
template <Problem P, int T>
inline bool backward_pass(const P& problem, const Settings<typename P::Scalar>& settings, Workspace<P, T>& w,
                          Solution<P, T>& sol) noexcept {
  using S = typename P::Scalar;
  constexpr int NU = P::NU;
  sol.V_x[detail::idx(T)] = w.l_x[detail::idx(T)];
  sol.V_xx[detail::idx(T)] = w.l_xx[detail::idx(T)];
  w.d1 = S(0);
  w.d2 = S(0);
  S grad_sum = S(0);
  for (int t = T - 1; t >= 0; --t) {
    const auto i = detail::idx(t);
    const auto& fx = sol.f_x[i];
    const auto& fu = sol.f_u[i];
    const auto& Vx1 = sol.V_x[i + 1];
    const auto& Vxx1 = sol.V_xx[i + 1];
    // Q's expansion. f_x' and f_u' first (two transposes), so that f_x' V and f_u' V are plain products
    // and Q_x, Q_u plain matrix-vector products (V is symmetric bit for bit: mirror_lower below).
    kernels::transpose(fx, w.fxT);
    kernels::transpose(fu, w.fuT);
    kernels::gemv(w.fxT, Vx1, &w.l_x[i], w.Q_x);
    kernels::gemv(w.fuT, Vx1, &w.l_u[i], w.Q_u);
    kernels::gemm(w.fxT, Vxx1, nullptr, w.AtV);
    kernels::gemm(Vxx1, fu, nullptr, w.VB);
    kernels::transpose(w.l_ux[i], w.Q_xu);
    kernels::gemm_acc(w.AtV, fu, w.Q_xu);
    auto& Quu = sol.Q_uu[i];
    kernels::gemm(w.fuT, w.VB, &w.l_uu[i], Quu);
    if constexpr (HasDynamicsHessian<P>) {
      if (settings.mode == SolverMode::full_ddp) {
        w.H_xx.setZero();
        w.H_ux.setZero();
        w.H_uu.setZero();
        problem.dynamics_hessian(w.data, sol.x_bar[i], sol.u_bar[i], t, Vx1, w.H_xx, w.H_ux, w.H_uu);
        w.H_xx += w.l_xx[i];  // Q_xx's constant part with the second-order term
        w.Q_xu += w.H_ux.transpose();
        Quu += w.H_uu;
      }
    }
    // One reduction instead of three element-wise scans: the sum is finite iff every term is (up to
    // an overflow of the sum near 1e308, which is rejected too).
    if (!is_finite(w.Q_u.sum() + Quu.sum() + w.Q_xu.sum())) return false;
    w.L = Quu;
    w.L.diagonal().array() += w.regularisation;
    auto& k = sol.k[i];
    auto& K = sol.K[i];
    const bool factorised = kernels::ldlt_in_place<S, NU>(w.L, w.neg_inv_d);
    // The unconstrained step and gains in one solve (K' = -Q_xu H^-1, k = -H^-1 Q_u); with a box, the
    // step is kept when it is inside, else the box QP gives k and the free set, and the gains are
    // solved again with its masked factor.
    if (factorised) kernels::negated_spd_solve_right<S, P::NX, NU>(w.L, w.neg_inv_d, w.Q_xu, w.Kt, &w.Q_u, &w.k_free);
    std::uint32_t clamped = 0u;
    if (w.bounded) {
      const Vec<S, NU> lo = w.u_lower[i] - sol.u_bar[i];
      const Vec<S, NU> hi = w.u_upper[i] - sol.u_bar[i];
      const bool inside = factorised && (w.k_free.array() >= lo.array()).all() && (w.k_free.array() <= hi.array()).all();
      if (inside) {
        k = w.k_free;
      } else {
        w.Q_uu_reg = Quu;
        w.Q_uu_reg.diagonal().array() += w.regularisation;
        box_qp<S, NU>(w.Q_uu_reg, w.Q_u, lo, hi, k, settings.box_qp_max_iterations, w.qp);
        if (w.qp.status == BoxQpStatus::not_positive_definite) return false;
        k = w.qp.x;
        clamped = w.qp.clamped;
        kernels::ldlt_from_cholesky<S, NU>(w.qp.factor.matrixLLT(), w.L, w.neg_inv_d);
        // K' = -Z H_ff^-1 with Z = Q_xu, its clamped columns zeroed: the clamped columns of K' are
        // exactly zero (the masked factor is the identity there).
        w.Z = w.Q_xu;
        for (int r = 0; r < NU; ++r)
          if ((clamped >> r) & 1u) w.Z.col(r).setZero();
        kernels::negated_spd_solve_right<S, P::NX, NU>(w.L, w.neg_inv_d, w.Z, w.Kt);
      }
    } else {
      if (!factorised) return false;
      k = w.k_free;
    }
    sol.clamped[i] = clamped;
    kernels::transpose(w.Kt, K);
    // Value function (the unregularised Q_uu, as Tassa et al.): exact for clamped gains too.
    // V_x = Q_x + K' (Q_uu k + Q_u) + Q_xu k;  V_xx = Q_xx + (2 Q_xu + K' Q_uu) K, lower triangle, mirrored.
    kernels::gemv(Quu, k, nullptr, w.Quu_k);
    w.d1 += k.dot(w.Q_u);
    w.d2 += k.dot(w.Quu_k);
    w.Quu_k += w.Q_u;
    auto& Vx = sol.V_x[i];
    auto& Vxx = sol.V_xx[i];
    kernels::gemv(w.Kt, w.Quu_k, &w.Q_x, Vx);
    kernels::gemv_acc(w.Q_xu, k, Vx);
    w.Mt = S(2) * w.Q_xu;
    kernels::gemm_acc(w.Kt, Quu, w.Mt);
    // Q_xx = l_xx (+ H_xx) + f_x' V' f_x is never formed on its own: V_xx needs only its lower triangle.
    const auto& Qxx0 = settings.mode == SolverMode::full_ddp && HasDynamicsHessian<P> ? w.H_xx : w.l_xx[i];
    kernels::gemm_lower(w.AtV, fx, w.Mt, K, Qxx0, Vxx);
    kernels::mirror_lower<S, P::NX>(Vxx, Vxx);
    S gmax = S(0);
    for (int r = 0; r < NU; ++r) {
      const S g = std::abs(k(r)) / (std::abs(sol.u_bar[i](r)) + S(1));
      gmax = g > gmax ? g : gmax;
    }
    grad_sum += gmax;
  }
  sol.gradient_norm = grad_sum / S(T);
  sol.expected_reduction = std::abs(w.d1 + S(0.5) * w.d2);
  sol.regularisation = w.regularisation;
  return all_finite(sol.V_xx[0]) && all_finite(sol.V_x[0]);
}

// The line-search candidate for step a: u = clamp(u_bar + a k + K (x - x_bar)), rolled out into
// work.x_try / work.u_try. Returns its cost (may be non-finite: the caller rejects it).
template <Problem P, int T>
inline typename P::Scalar forward_pass(const P& problem, Workspace<P, T>& w, const Solution<P, T>& sol,
                                       typename P::Scalar alpha) noexcept {
  using S = typename P::Scalar;
  w.x_try[0] = w.x0;
  S cost = S(0);
  for (int t = 0; t < T; ++t) {
    const auto i = detail::idx(t);
    auto& u = w.u_try[i];
    u = sol.u_bar[i] + alpha * sol.k[i];
    u.noalias() += sol.K[i] * (w.x_try[i] - sol.x_bar[i]);
    if (w.bounded) u = u.cwiseMax(w.u_lower[i]).cwiseMin(w.u_upper[i]);
    cost += problem.running(w.data, w.x_try[i], u, t, w.x_try[i + 1]);
  }
  cost += problem.terminal(w.data, w.x_try[detail::idx(T)]);
  return cost;
}

namespace detail {
template <Problem P, int T>
inline void zero_gains(Solution<P, T>& sol) noexcept {
  for (auto& k : sol.k) k.setZero();
  for (auto& K : sol.K) K.setZero();
  for (auto& c : sol.clamped) c = 0u;
}
template <Problem P, int T>
inline SolverStatus finish(Workspace<P, T>& w, Solution<P, T>& sol, SolverStatus s) noexcept {
  w.phase = SolverPhase::idle;
  sol.status = s;
  return s;
}
}  // namespace detail

// ---- the entry points --------------------------------------------------------------------------------

// Starts a solve from x0 with sol.u_bar as the initial guess (clamped into the box): rollout and
// derivatives. Returns in_progress, or:
//   non_finite_input  x0, sol.u_bar, the control box (NaN, lower > upper) or the problem (valid() false)
//                     unusable. sol.u_bar := the box-clamped zero control, x_bar := x0 (or 0), gains 0.
//   rollout_diverged  the initial rollout is non-finite. u_bar kept (clamped), x_bar's non-finite tail
//                     replaced by its last finite state, gains 0.
template <Problem P, int T>
inline SolverStatus begin(const P& problem, const Settings<typename P::Scalar>& settings, Workspace<P, T>& w,
                          Solution<P, T>& sol, const StateOf<P>& x0) noexcept {
  using S = typename P::Scalar;
  sol.iterations = 0;
  sol.backward_passes = 0;
  sol.cost = S(0);
  sol.expected_reduction = S(0);
  sol.gradient_norm = S(0);
  sol.last_step = S(0);
  w.attempts = 0;
  w.regularisation = settings.regularisation_initial;
  sol.regularisation = w.regularisation;
  detail::zero_gains(sol);
  bool ok = all_finite(x0);
  if constexpr (HasValidity<P>) ok = ok && static_cast<bool>(problem.valid());
  w.bounded = false;
  for (int t = 0; t < T; ++t) {
    const auto i = detail::idx(t);
    problem.control_bounds(t, w.u_lower[i], w.u_upper[i]);
    for (int r = 0; r < P::NU; ++r) {
      const S lo = w.u_lower[i](r);
      const S hi = w.u_upper[i](r);
      if (std::isnan(lo) || std::isnan(hi) || lo > hi) {
        ok = false;
        w.u_lower[i](r) = S(0);
        w.u_upper[i](r) = S(0);
      }
      if (std::isfinite(lo) || std::isfinite(hi)) w.bounded = true;
    }
  }
  for (const auto& u : sol.u_bar) ok = ok && all_finite(u);
  if (!ok) {
    for (int t = 0; t < T; ++t) {
      const auto i = detail::idx(t);
      sol.u_bar[i] = Vec<S, P::NU>::Zero().cwiseMax(w.u_lower[i]).cwiseMin(w.u_upper[i]);
    }
    const StateOf<P> xs = all_finite(x0) ? x0 : StateOf<P>::Zero();
    for (auto& x : sol.x_bar) x = xs;
    w.x0 = xs;
    return detail::finish(w, sol, SolverStatus::non_finite_input);
  }
  for (int t = 0; t < T; ++t) {
    const auto i = detail::idx(t);
    if (w.bounded) sol.u_bar[i] = sol.u_bar[i].cwiseMax(w.u_lower[i]).cwiseMin(w.u_upper[i]);
  }
  w.x0 = x0;
  sol.cost = rollout(problem, w, sol.u_bar, sol.x_bar);
  bool finite = is_finite(sol.cost);
  for (int t = 1; t <= T; ++t) {
    const auto i = detail::idx(t);
    if (!all_finite(sol.x_bar[i])) {
      finite = false;
      sol.x_bar[i] = sol.x_bar[i - 1];
    }
  }
  if (!finite) {
    sol.cost = S(0);
    return detail::finish(w, sol, SolverStatus::rollout_diverged);
  }
  compute_derivatives(problem, w, sol);
  w.phase = SolverPhase::need_backward;
  sol.status = SolverStatus::in_progress;
  return SolverStatus::in_progress;
}

// Continues a begun solve by at most max_steps backward passes (each followed by its line search).
// Returns in_progress when the slice ended first, else the final status (converged, iteration_budget,
// line_search_failed, regularisation_exhausted; not_started when nothing was begun). On
// regularisation_exhausted the gains are zeroed (u = u_bar is the safe law); on every other exit they
// are those of the last backward pass at the nominal. The nominal is always finite and inside the box.
template <Problem P, int T>
inline SolverStatus iterate(const P& problem, const Settings<typename P::Scalar>& settings, Workspace<P, T>& w,
                            Solution<P, T>& sol, int max_steps) noexcept {
  using S = typename P::Scalar;
  if (w.phase != SolverPhase::need_backward)
    return sol.status == SolverStatus::in_progress ? SolverStatus::not_started : sol.status;
  // Hard bound on the work of a whole solve: every accepted step may be preceded by a full climb of the
  // regularisation from its minimum to its maximum.
  const int max_attempts = (settings.max_iterations + 1) * 64;
  for (int step = 0; step < max_steps; ++step) {
    if (w.attempts >= max_attempts) return detail::finish(w, sol, SolverStatus::iteration_budget);
    ++w.attempts;
    ++sol.backward_passes;
    if (!backward_pass(problem, settings, w, sol)) {
      const S next = w.regularisation * settings.regularisation_factor;
      w.regularisation = next > settings.regularisation_step ? next : settings.regularisation_step;
      if (!(w.regularisation <= settings.regularisation_max)) {
        detail::zero_gains(sol);
        return detail::finish(w, sol, SolverStatus::regularisation_exhausted);
      }
      continue;
    }
    if (sol.expected_reduction < settings.stop_expected_reduction || sol.gradient_norm < settings.stop_gradient)
      return detail::finish(w, sol, SolverStatus::converged);
    if (sol.iterations >= settings.max_iterations) return detail::finish(w, sol, SolverStatus::iteration_budget);
    bool accepted = false;
    S alpha = S(1);
    for (int ls = 0; ls < settings.line_search_steps; ++ls) {
      w.cost_try = forward_pass(problem, w, sol, alpha);
      const S expected = -(alpha * w.d1 + S(0.5) * alpha * alpha * w.d2);
      const S actual = sol.cost - w.cost_try;
      if (is_finite(w.cost_try) && expected > S(0) && actual > S(0) && actual > settings.acceptance_ratio * expected) {
        bool finite = true;
        for (const auto& x : w.x_try) finite = finite && all_finite(x);
        if (finite) {
          accepted = true;
          break;
        }
      }
      alpha *= S(0.5);
    }
    if (!accepted) {
      const S next = w.regularisation * settings.regularisation_factor;
      w.regularisation = next > settings.regularisation_step ? next : settings.regularisation_step;
      if (!(w.regularisation <= settings.regularisation_max))
        return detail::finish(w, sol, SolverStatus::line_search_failed);
      continue;
    }
    sol.x_bar = w.x_try;
    sol.u_bar = w.u_try;
    sol.cost = w.cost_try;
    sol.last_step = alpha;
    ++sol.iterations;
    if (alpha >= S(0.5)) {
      const S next = w.regularisation / settings.regularisation_factor;
      w.regularisation = next > settings.regularisation_min ? next : settings.regularisation_min;
    }
    compute_derivatives(problem, w, sol);
  }
  return SolverStatus::in_progress;
}

// A whole solve: begin() then iterate() until it ends. Returns the final status (see begin/iterate).
template <Problem P, int T>
inline SolverStatus solve(const P& problem, const Settings<typename P::Scalar>& settings, Workspace<P, T>& w,
                          Solution<P, T>& sol, const StateOf<P>& x0) noexcept {
  const SolverStatus s = begin(problem, settings, w, sol, x0);
  if (s != SolverStatus::in_progress) return s;
  const int bound = (settings.max_iterations + 1) * 64 + 1;
  return iterate(problem, settings, w, sol, bound);
}

// Convenience bundle (host code, tests): the four parts in one object. Large: allocate it statically or
// once at initialisation, never on a small stack.
template <Problem P, int T>
struct Solver {
  using S = typename P::Scalar;
  Settings<S> settings{};
  Workspace<P, T> workspace{};
  Solution<P, T> solution{};
  SolverStatus solve(const P& problem, const StateOf<P>& x0) noexcept {
    return ddp::solve(problem, settings, workspace, solution, x0);
  }
};

}  // namespace retro::ddp
