#pragma once
// Derivatives of the dynamics.
//
//   rnea_derivatives   d tau / d q and d tau / d qd of inverse dynamics (d tau / d qdd = M)
//   aba_derivatives    d qdd / d q, d qdd / d qd, d qdd / d tau of forward dynamics (no friction)
//   (the TCP position derivative d p / d q is tcp_position_jacobian in kinematics.hpp; Jdot qd is
//    tcp_jacobian_dot_times_qd there too)
//
// Method (docs/model.md has the benchmark that decided it): forward-mode automatic differentiation of the
// RNEA kernel with a fixed-size 14-direction dual number (7 for q, 7 for qd), model parameters kept as
// plain numbers, then the identity of Carpentier and Mansard (RSS 2018):
//   qdd = ABA(q, qd, tau)  =>  d qdd / d x = -M^{-1} d RNEA(q, qd, qdd) / d x   (x = q, qd),
//                              d qdd / d tau = M^{-1}.
// The derivatives are exact to rounding (no step size), allocation-free and deterministic.
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/dual.hpp"
#include "retro/model/dynamics.hpp"

namespace retro::model {

// d tau / d q and d tau / d qd of rnea(q, qd, qdd) (N m / rad, N m s / rad), gravity included.
// Failure: non-finite q, qd or qdd -> non_finite_input, both outputs 0.
template <typename S>
inline ModelStatus rnea_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                    const In<JointVec<S>>& qd, const In<JointVec<S>>& qdd, Mat<S, kJoints, kJoints>& dtau_dq,
                                    Mat<S, kJoints, kJoints>& dtau_dqd) noexcept {
  static_assert(std::is_floating_point_v<S>, "derivatives need a floating-point model scalar");
  if (!all_finite(q) || !all_finite(qd) || !all_finite(qdd)) {
    dtau_dq.setZero();
    dtau_dqd.setZero();
    return ModelStatus::non_finite_input;
  }
  auto& ws = data.derivative;
  using D = typename detail::DerivativeScratch<S>::D;
  for (int i = 0; i < kJoints; ++i) {
    ws.q(i) = D::variable(q(i), i);
    ws.qd(i) = D::variable(qd(i), kJoints + i);
    ws.qdd(i) = D(qdd(i));
  }
  detail::rnea_kernel<true, true, true>(model, ws.rnea, ws.q, ws.qd, ws.qdd, ws.tau);
  for (int i = 0; i < kJoints; ++i) {
    for (int j = 0; j < kJoints; ++j) {
      dtau_dq(i, j) = ws.tau(i).v(j);
      dtau_dqd(i, j) = ws.tau(i).v(kJoints + j);
    }
  }
  return ModelStatus::ok;
}

// Partial derivatives of qdd = aba(q, qd, tau) (no friction): d qdd / d q (1/s^2), d qdd / d qd (1/s),
// d qdd / d tau = M^{-1} (1 / (kg m^2)).
// Failure: non-finite input -> non_finite_input, all three outputs 0. not_positive_definite (cannot
// happen for a physical model) -> all three 0.
template <typename S>
inline ModelStatus aba_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                   const In<JointVec<S>>& qd, const In<JointVec<S>>& tau, Mat<S, kJoints, kJoints>& dqdd_dq,
                                   Mat<S, kJoints, kJoints>& dqdd_dqd, Mat<S, kJoints, kJoints>& dqdd_dtau) noexcept {
  static_assert(std::is_floating_point_v<S>, "derivatives need a floating-point model scalar");
  auto fail = [&](ModelStatus st) {
    dqdd_dq.setZero();
    dqdd_dqd.setZero();
    dqdd_dtau.setZero();
    return st;
  };
  JointVec<S> qdd;
  ModelStatus st = aba(model, data, q, qd, tau, qdd);
  if (st != ModelStatus::ok) return fail(st);
  auto& ws = data.derivative;
  st = rnea_derivatives(model, data, q, qd, qdd, ws.dtau_dq, ws.dtau_dqd);
  if (st != ModelStatus::ok) return fail(st);
  st = mass_matrix_cholesky(model, data, q, data.mass_matrix_cholesky_factor);
  if (st != ModelStatus::ok) return fail(st);
  const Mat<S, kJoints, kJoints>& l = data.mass_matrix_cholesky_factor;
  ws.minv.setIdentity();
  cholesky_solve_in_place(l, ws.minv);
  // Symmetrise M^{-1} (the two triangular solves leave rounding-level asymmetry).
  for (int i = 0; i < kJoints; ++i)
    for (int j = i + 1; j < kJoints; ++j) {
      const S m = S(0.5) * (ws.minv(i, j) + ws.minv(j, i));
      ws.minv(i, j) = m;
      ws.minv(j, i) = m;
    }
  dqdd_dtau = ws.minv;
  dqdd_dq.noalias() = -ws.minv * ws.dtau_dq;
  dqdd_dqd.noalias() = -ws.minv * ws.dtau_dqd;
  return ModelStatus::ok;
}

}  // namespace retro::model
