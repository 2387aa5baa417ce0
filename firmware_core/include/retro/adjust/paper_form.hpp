#pragma once
// RETRO adjustment in the paper's form (Dastider, Fang, Lin; docs/retro_math.md sections 3-6):
//   z_t = exp(-dV_t / eta),  z_t = e^{-dL_t/eta} g[z](o_t),  g[z](o_t) = sum_{j>=t} P_tj z_j,
//   P_tj = p(o_j) / S_t (j >= t),  S_t = sum_{j>=t} p(o_j)        (row-normalised upper-triangular P)
//   first exit at the terminal knot T:  z_T = e^{-dL_T/eta},
//   z_N = (diag(e^{dL_N/eta}) - P_NN)^-1 P_NT z_T                 (the paper's partitioned solve)
// solved in O(T) with suffix sums: z_t = A_{t+1} / (expm1(dL_t/eta) S_t + S_{t+1}), A_t = sum_{j>=t} p_j z_j.
// The gradient y_t = (dz_t/dx_t) / z_t of the whole recursion is propagated backwards through the
// linearised dynamics with the costate-like suffix vector Gamma_t = sum_{j>=t} p_j z_j Phi(j,t)^T y_j:
//   y_T = -g_T / eta,   y_t = f_x^T Gamma_{t+1} / A_{t+1} - (e^{dL_t/eta} S_t / D_t) g_t / eta,
//   Gamma_t = f_x^T Gamma_{t+1} + p_t z_t y_t,      g_t = H_t^T W_t (mu_t - mu'_t) = d dL_t / dx_t.
// With lambda_t = d dV_t / dx_t = -eta y_t, the HJB law gives (discrete time, the control acts on t+1)
//   delta_u_t = -step_scale R_t^-1 f_u[t]^T lambda_{t+1},   R_t = l_uu[t] (or Q_uu[t], see ControlMetric).
// Cost O(T NX^2) for the sweep plus O(T NU^3) for the 7x7 Cholesky factors; no allocation.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Cholesky>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/belief_shift.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::adjust {

// Which matrix plays the paper's R_t in delta_u = -R^-1 B^T dV/dx.
enum class ControlMetric : std::uint8_t {
  cost_hessian = 0,  // R_t = l_uu[t], the running cost's control Hessian (the paper's HJB law)
  q_uu = 1,          // R_t = Q_uu[t] = l_uu + f_u^T V_xx f_u (+ 2nd-order terms): the one-step Newton metric
};

template <typename Scalar>
struct PaperSettings {
  Scalar eta = Scalar(1);          // temperature (cost units): z = exp(-dV / eta); > 0
  Scalar p_min = Scalar(1e-6);     // floor of the passive entries p(o_t), in (0, 1]
  Scalar step_scale = Scalar(1);   // multiplies delta_u (1 = the paper); finite
  ControlMetric metric = ControlMetric::cost_hessian;
};

// Scratch and diagnostics of one paper-form adjustment (read back freely after the call).
template <typename Scalar, int NX, int NU, int T>
struct PaperWorkspace {
  std::array<Scalar, detail::extent<T + 1>> delta_l{};    // dL_t = E_P'[L] - E_P[L] (cost units)
  std::array<Scalar, detail::extent<T + 1>> passive{};    // p(o_t) in [p_min, 1]
  std::array<Scalar, detail::extent<T + 1>> log_z{};      // log z_t (z itself may under/overflow; log z never does)
  std::array<Scalar, detail::extent<T + 1>> delta_v{};    // dV_t = -eta log z_t
  std::array<Vec<Scalar, NX>, detail::extent<T + 1>> dL_dx{};   // g_t = d dL_t / dx_t
  std::array<Vec<Scalar, NX>, detail::extent<T + 1>> dV_dx{};   // lambda_t = d dV_t / dx_t (through the recursion)
  std::array<Eigen::LLT<Mat3<Scalar>>, detail::extent<T + 1>> prior_llt{};
  Eigen::LLT<Mat<Scalar, NU, NU>> metric_llt{};
};

namespace detail {

template <typename Scalar>
[[nodiscard]] inline bool paper_settings_valid(const PaperSettings<Scalar>& s) noexcept {
  return is_finite(s.eta) && s.eta > Scalar(0) && is_finite(s.p_min) && s.p_min > Scalar(0) &&
         s.p_min <= Scalar(1) && is_finite(s.step_scale) &&
         (s.metric == ControlMetric::cost_hessian || s.metric == ControlMetric::q_uu);
}

// Checks the beliefs and fills delta_l, passive, dL_dx. Shared by both forms' input checks.
template <typename Scalar, int NX, int NU, int T>
[[nodiscard]] AdjustStatus belief_terms(const Nominal<Scalar, NX, NU, T>& n, BeliefArg<Scalar, T> prior,
                                        BeliefArg<Scalar, T> post, Scalar p_min,
                                        PaperWorkspace<Scalar, NX, NU, T>& ws) noexcept {
  for (std::size_t t = 0; t <= static_cast<std::size_t>(T); ++t) {
    if (!all_finite(prior[t].mean) || !all_finite(post[t].mean)) return AdjustStatus::invalid_input;
    if (!factor_covariance(prior[t].covariance, ws.prior_llt[t]) || !gaussian_valid(post[t]))
      return AdjustStatus::covariance_not_positive;
  }
  for (std::size_t t = 0; t <= static_cast<std::size_t>(T); ++t) {
    ws.delta_l[t] = expected_cost_change(n.task_point[t], n.target_weight[t], prior[t], post[t]);
    ws.passive[t] = passive_probability(prior[t], post[t], ws.prior_llt[t], p_min);
    const Vec3<Scalar> wd = n.target_weight[t] * (prior[t].mean - post[t].mean);
    ws.dL_dx[t].noalias() = n.task_jacobian[t].transpose() * wd;
    if (!is_finite(ws.delta_l[t]) || !all_finite(ws.dL_dx[t])) return AdjustStatus::invalid_input;
  }
  return AdjustStatus::ok;
}

}  // namespace detail

// The O(T) first-exit desirability solve with the gradient recursion, on already filled ws.delta_l,
// ws.passive and ws.dL_dx (exposed for tests and diagnostics; paper_adjust calls it).
// Fills log_z, delta_v and dV_dx. Failure: desirability_diverged (some D_t <= 1e-12 S_t, i.e.
// dL_t/eta <= log(1 - P_tt)), invalid_settings; then log_z, delta_v, dV_dx are zero.
template <typename Scalar, int NX, int NU, int T>
[[nodiscard]] AdjustStatus solve_desirability(const Nominal<Scalar, NX, NU, T>& n, Scalar eta,
                                              PaperWorkspace<Scalar, NX, NU, T>& ws) noexcept {
  using std::exp;
  using std::expm1;
  using std::log;
  const auto fail = [&ws](AdjustStatus st) noexcept {
    ws.log_z.fill(Scalar(0));
    ws.delta_v.fill(Scalar(0));
    for (auto& v : ws.dV_dx) v.setZero();
    return st;
  };
  if (!is_finite(eta) || !(eta > Scalar(0))) return fail(AdjustStatus::invalid_settings);
  const Scalar inv_eta = Scalar(1) / eta;
  constexpr auto kT = static_cast<std::size_t>(T);
  // Terminal knot (first exit): z_T = exp(-dL_T / eta). Everything below is kept in a scaled copy
  // (z_scaled = z / e^c) so that z never under/overflows; log z = log z_scaled + c.
  Scalar c = -ws.delta_l[kT] * inv_eta;
  ws.log_z[kT] = c;
  // ws.dV_dx holds y_t = (dz_t/dx_t)/z_t during the sweep and is converted to lambda = -eta y at the end.
  ws.dV_dx[kT] = -inv_eta * ws.dL_dx[kT];
  Scalar s_sum = ws.passive[kT];                 // S_{t+1}
  Scalar a_sum = ws.passive[kT];                 // A_{t+1} (scaled), z_T scaled = 1
  Vec<Scalar, NX> gamma = ws.passive[kT] * ws.dV_dx[kT];  // Gamma_{t+1} (scaled)
  Vec<Scalar, NX> tmp;
  for (std::size_t i = kT; i-- > 0;) {
    const Scalar p = ws.passive[i];
    const Scalar s_t = s_sum + p;
    const Scalar e = expm1(ws.delta_l[i] * inv_eta);
    const Scalar d = e * s_t + s_sum;            // e^{dL/eta} S_t - p_t, without cancellation
    if (!(d > Scalar(1e-12) * s_t) || !is_finite(d)) return fail(AdjustStatus::desirability_diverged);
    const Scalar zs = a_sum / d;
    ws.log_z[i] = log(zs) + c;
    tmp.noalias() = n.f_x[i].transpose() * gamma;
    const Scalar w = (e + Scalar(1)) * s_t / d;
    ws.dV_dx[i] = tmp / a_sum - (w * inv_eta) * ws.dL_dx[i];
    a_sum += p * zs;
    gamma = tmp + (p * zs) * ws.dV_dx[i];
    s_sum = s_t;
    if (a_sum > Scalar(1e100) || a_sum < Scalar(1e-100)) {  // rescale; bounded: one per step at most
      c += log(a_sum);
      gamma /= a_sum;
      a_sum = Scalar(1);
    }
    if (!is_finite(ws.log_z[i])) return fail(AdjustStatus::desirability_diverged);
    if (!all_finite(ws.dV_dx[i])) return fail(AdjustStatus::invalid_input);  // a non-finite f_x
  }
  for (std::size_t t = 0; t <= kT; ++t) {
    ws.delta_v[t] = -eta * ws.log_z[t];
    ws.dV_dx[t] *= -eta;
  }
  return AdjustStatus::ok;
}

// One paper-form adjustment: delta_u_t = -step_scale R_t^-1 f_u[t]^T lambda_{t+1} (clamped controls:
// zero), delta_x by the linearised forward sweep. Does not test the KL threshold (detect_shift does).
// Failure modes: invalid_settings, invalid_input (non-finite nominal or belief), covariance_not_positive,
// desirability_diverged, control_metric_not_positive. On failure out is all zero with out.status set.
template <typename Scalar, int NX, int NU, int T>
AdjustStatus paper_adjust(const Nominal<Scalar, NX, NU, T>& n, BeliefArg<Scalar, T> prior,
                          BeliefArg<Scalar, T> posterior, const PaperSettings<Scalar>& settings,
                          PaperWorkspace<Scalar, NX, NU, T>& ws, Adjustment<Scalar, NX, NU, T>& out) noexcept {
  out.begin(AdjustForm::paper, n.plan_revision);
  const auto fail = [&out](AdjustStatus st) noexcept { return out.fail(st); };
  if (!detail::paper_settings_valid(settings)) return fail(AdjustStatus::invalid_settings);
  // The nominal is not scanned here (O(T NX^2) checks would cost as much as the adjustment): a
  // non-finite entry propagates into dL, the gradients or delta_u, which are all checked.
  if (!is_finite(n.dt_s)) return fail(AdjustStatus::invalid_input);
  AdjustStatus st = detail::belief_terms(n, prior, posterior, settings.p_min, ws);
  if (st != AdjustStatus::ok) return fail(st);
  st = solve_desirability(n, settings.eta, ws);
  if (st != AdjustStatus::ok) return fail(st);
  Vec<Scalar, NU> rhs;
  for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t) {
    const Mat<Scalar, NU, NU>& m = settings.metric == ControlMetric::q_uu ? n.Q_uu[t] : n.l_uu[t];
    if (!detail::factor_masked(m, n.u_free[t], ws.metric_llt)) return fail(AdjustStatus::control_metric_not_positive);
    rhs.noalias() = n.f_u[t].transpose() * ws.dV_dx[t + 1];
    detail::solve_masked(ws.metric_llt, n.u_free[t], rhs, out.delta_u[t]);
    out.delta_u[t] *= -settings.step_scale;
  }
  detail::forward_sweep(n, out);
  for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t)
    if (!all_finite(out.delta_u[t]) || !all_finite(out.delta_x[t + 1])) return fail(AdjustStatus::invalid_input);
  out.status = AdjustStatus::ok;
  return AdjustStatus::ok;
}

}  // namespace retro::adjust
