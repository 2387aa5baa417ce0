#pragma once
// RETRO adjustment in the first-order sensitivity form (docs/retro_math.md section 7): the exact
// first-order change of the DDP optimum when the target o_t (a parameter of the cost) moves by d_t.
// The target term 1/2 (h(x) - o)^T W (h(x) - o) has l_xp d = -H^T W d and l_up = 0. One backward sweep
// with the DDP's own Q_uu and K (v_t = dV_x/do . d along the nominal):
//   v_T = -H_T^T W_T d_T
//   dQ_x = -H_t^T W_t d_t + f_x^T v_{t+1},  dQ_u = f_u^T v_{t+1}
//   dk_t = -Q_uu^-1 dQ_u   (free controls only),   v_t = dQ_x + K_t^T dQ_u
// and one forward sweep with the feedback gains:
//   delta_x_0 = 0,  delta_u_t = dk_t + K_t delta_x_t,  delta_x_{t+1} = f_x delta_x_t + f_u delta_u_t.
// Exact (not only first order) for a linear-quadratic problem. Both sweeps are matrix-vector products
// only, O(T NX^2) per adjustment: prepare_sensitivity caches, once per linearisation (O(T (NU^3 + NX^2
// NU))), the two matrices the backward sweep needs (SensitivityCache). No allocation.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include <Eigen/Cholesky>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/belief_shift.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::adjust {

// Cache: for one linearisation, the backward sweep folded into two matrices per step. With P_t =
// diag(u_free[t]) (a clamped control does not move) and Q_uu restricted to the free controls,
//   dk_t = -P Q_uu^-1 P f_u^T v_{t+1}           = feedforward_gain[t] v_{t+1}
//   v_t  = f_x^T v_{t+1} + K^T P f_u^T v_{t+1} - H^T W d_t
//        = (f_x + f_u P K)^T v_{t+1} - H^T W d_t = value_transition[t] v_{t+1} - H^T W d_t.
// Why cached: they depend on the linearisation only, and the catching controller adjusts at every
// tick between re-linearisations, so an adjustment is two matrix-vector products per step instead of
// two triangular solves and the masking (bench_adjust; figures in docs/results.md).
// Memory: (NX^2 + NU NX) scalars per step.
template <typename Scalar, int NX, int NU, int T>
struct SensitivityCache {
  std::array<Mat<Scalar, NX, NX>, detail::extent<T>> value_transition{};  // (f_x + f_u P K)^T
  std::array<Mat<Scalar, NU, NX>, detail::extent<T>> feedforward_gain{};  // -P Q_uu^-1 P f_u^T
  std::uint32_t linearisation_revision = 0;
  bool valid = false;
};

template <typename Scalar, int NX, int NU, int T>
struct SensitivityWorkspace {
  std::array<Vec<Scalar, NX>, detail::extent<T + 1>> v{};       // v_t = (d V_x / d o) d, the value-gradient change
  std::array<Vec<Scalar, NU>, detail::extent<T>> dk{};          // feedforward change
  std::array<Vec3<Scalar>, detail::extent<T + 1>> d_target{};   // d_t = mu'_t - mu_t (m)
};

// Builds the cache once per linearisation: factors Q_uu[t] on the free controls and forms the two
// matrices above. Failure modes: invalid_input (non-finite nominal, or a cached matrix that overflows),
// control_metric_not_positive (a Q_uu not positive definite on the free controls: the DDP solution is
// not a strict local minimum). On failure cache.valid is false.
template <typename Scalar, int NX, int NU, int T>
AdjustStatus prepare_sensitivity(const Nominal<Scalar, NX, NU, T>& n, SensitivityCache<Scalar, NX, NU, T>& cache) noexcept {
  cache.valid = false;
  if (!nominal_finite(n)) return AdjustStatus::invalid_input;
  Eigen::LLT<Mat<Scalar, NU, NU>> q_uu_llt;
  Mat<Scalar, NU, NX> rhs, gain;  // P f_u^T and P K
  Mat<Scalar, NX, NX> closed_loop;
  for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t) {
    // factor_masked puts the identity on the clamped rows and columns, so a right-hand side that is zero
    // there gives zero there: one solve with all NX columns is the masked solve of each.
    if (!detail::factor_masked(n.Q_uu[t], n.u_free[t], q_uu_llt)) return AdjustStatus::control_metric_not_positive;
    rhs = n.f_u[t].transpose();
    gain = n.K[t];
    for (int i = 0; i < NU; ++i)
      if (n.u_free[t](i) == Scalar(0)) {
        rhs.row(i).setZero();
        gain.row(i).setZero();
      }
    cache.feedforward_gain[t] = -q_uu_llt.solve(rhs);
    for (int i = 0; i < NU; ++i)  // exactly zero (not -0) for a clamped control
      if (n.u_free[t](i) == Scalar(0)) cache.feedforward_gain[t].row(i).setZero();
    closed_loop = n.f_x[t];
    // lazyProduct: at 13..14 x 7 x 13..14 Eigen's default GEMM path costs more than the products
    // themselves; one matrix solve for all columns beats per-column solves (bench_adjust).
    closed_loop.noalias() += n.f_u[t].lazyProduct(gain);
    cache.value_transition[t] = closed_loop.transpose();
    if (!all_finite(cache.value_transition[t]) || !all_finite(cache.feedforward_gain[t])) return AdjustStatus::invalid_input;
  }
  cache.linearisation_revision = n.linearisation_revision;
  cache.valid = true;
  return AdjustStatus::ok;
}

// The sensitivity adjustment for a given target displacement d_t (t = 0..T, m), plus a change g_T of the
// terminal cost's state gradient from any other terminal parameter (for a term 1/2 |G x - w|^2_Wv whose
// reference w moves by dw, g_T = -G^T Wv dw; zero for none). Both enter linearly: v_T = -H_T^T W_T d_T + g_T.
// Failure modes: not_prepared (cache invalid or for another linearisation), invalid_input (non-finite
// nominal, displacement or g_T). On failure out is all zero with out.status set.
template <typename Scalar, int NX, int NU, int T>
AdjustStatus sensitivity_adjust_displacement(const Nominal<Scalar, NX, NU, T>& n,
                                             const SensitivityCache<Scalar, NX, NU, T>& cache,
                                             std::type_identity_t<std::span<const Vec3<Scalar>, static_cast<std::size_t>(T + 1)>> d,
                                             const Vec<Scalar, NX>& terminal_gradient_change,
                                             SensitivityWorkspace<Scalar, NX, NU, T>& ws,
                                             Adjustment<Scalar, NX, NU, T>& out) noexcept {
  out.begin(AdjustForm::sensitivity, n.plan_revision);
  const auto fail = [&out](AdjustStatus st) noexcept { return out.fail(st); };
  if (!cache.valid || cache.linearisation_revision != n.linearisation_revision) return fail(AdjustStatus::not_prepared);
  // The nominal was checked by prepare_sensitivity for this linearisation; the plan part (task points,
  // weights) enters only through v and delta_u, which are checked below.
  constexpr auto kT = static_cast<std::size_t>(T);
  for (std::size_t t = 0; t <= kT; ++t)
    if (!all_finite(d[t])) return fail(AdjustStatus::invalid_input);
  if (!all_finite(terminal_gradient_change)) return fail(AdjustStatus::invalid_input);
  Vec3<Scalar> wd = n.target_weight[kT] * d[kT];
  ws.v[kT] = terminal_gradient_change;
  ws.v[kT].noalias() -= n.task_jacobian[kT].transpose() * wd;
  for (std::size_t i = kT; i-- > 0;) {
    wd.noalias() = n.target_weight[i] * d[i];
    ws.dk[i].noalias() = cache.feedforward_gain[i] * ws.v[i + 1];
    ws.v[i].noalias() = cache.value_transition[i] * ws.v[i + 1];
    ws.v[i].noalias() -= n.task_jacobian[i].transpose() * wd;
  }
  out.delta_x[0].setZero();
  for (std::size_t t = 0; t < kT; ++t) {
    out.delta_u[t] = ws.dk[t];
    out.delta_u[t].noalias() += n.K[t] * out.delta_x[t];
    out.delta_x[t + 1].noalias() = n.f_x[t] * out.delta_x[t];
    out.delta_x[t + 1].noalias() += n.f_u[t] * out.delta_u[t];
  }
  for (std::size_t t = 0; t < kT; ++t)
    if (!all_finite(out.delta_u[t]) || !all_finite(out.delta_x[t + 1])) return fail(AdjustStatus::invalid_input);
  out.status = AdjustStatus::ok;
  return AdjustStatus::ok;
}

// The sensitivity adjustment for a belief shift: d_t = mu'_t - mu_t (the quadratic cost's expectation
// depends on the covariance only through a constant trace term, which does not move the optimum).
// Failure modes: those of sensitivity_adjust_displacement, plus invalid_input for a non-finite mean.
template <typename Scalar, int NX, int NU, int T>
AdjustStatus sensitivity_adjust(const Nominal<Scalar, NX, NU, T>& n, const SensitivityCache<Scalar, NX, NU, T>& cache,
                                BeliefArg<Scalar, T> prior, BeliefArg<Scalar, T> posterior,
                                SensitivityWorkspace<Scalar, NX, NU, T>& ws,
                                Adjustment<Scalar, NX, NU, T>& out) noexcept {
  for (std::size_t t = 0; t <= static_cast<std::size_t>(T); ++t) ws.d_target[t] = posterior[t].mean - prior[t].mean;
  return sensitivity_adjust_displacement(n, cache,
                                         std::span<const Vec3<Scalar>, static_cast<std::size_t>(T + 1)>(ws.d_target),
                                         Vec<Scalar, NX>::Zero().eval(), ws, out);
}

}  // namespace retro::adjust
