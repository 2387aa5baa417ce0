#pragma once
// Derivatives of the dynamics.
//
//   rnea_derivatives   d tau / d q and d tau / d qd of inverse dynamics (d tau / d qdd = M)
//   aba_derivatives    d qdd / d q, d qdd / d qd, d qdd / d tau of forward dynamics (no friction)
//   (the TCP position derivative d p / d q is tcp_position_jacobian in kinematics.hpp; Jdot qd is
//    tcp_jacobian_dot_times_qd there too)
//
// Method (docs/model.md has the benchmark that decided it): analytic RNEA derivatives in the base frame
// (Carpentier and Mansard, RSS 2018; formulas at rnea_derivatives), then their identity
//   qdd = ABA(q, qd, tau)  =>  d qdd / d x = -M^{-1} d RNEA(q, qd, qdd) / d x   (x = q, qd),
//                              d qdd / d tau = M^{-1}.
// The derivatives are exact to rounding (no step size), allocation-free and deterministic. The
// forward-mode alternative (14-direction dual numbers through the RNEA kernel) is kept as
// rnea_derivatives_dual: it is the independent cross-check in the tests and was several times slower.
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/dual.hpp"
#include "retro/model/dynamics.hpp"

namespace retro::model {

namespace detail {
template <typename S>
using V6 = Vec<S, 6>;
template <typename S>
using M6 = Mat<S, 6, 6>;

// Spatial motion cross product [w; v] x [w2; v2] = [w x w2; w x v2 + v x w2].
template <typename S>
inline V6<S> motion_cross(const V6<S>& a, const V6<S>& b) noexcept {
  V6<S> r;
  const Vec3<S> w = a.template head<3>(), v = a.template tail<3>();
  const Vec3<S> w2 = b.template head<3>(), v2 = b.template tail<3>();
  r.template head<3>() = w.cross(w2);
  r.template tail<3>() = w.cross(v2) + v.cross(w2);
  return r;
}
// Spatial force cross product [w; v] x* [n; f] = [w x n + v x f; w x f].
template <typename S>
inline V6<S> force_cross(const V6<S>& a, const V6<S>& f) noexcept {
  V6<S> r;
  const Vec3<S> w = a.template head<3>(), v = a.template tail<3>();
  const Vec3<S> n = f.template head<3>(), l = f.template tail<3>();
  r.template head<3>() = w.cross(n) + v.cross(l);
  r.template tail<3>() = w.cross(l);
  return r;
}
}  // namespace detail

// d tau / d q and d tau / d qd of rnea(q, qd, qdd) (N m / rad, N m s / rad), gravity included.
// Analytic, world-frame, O(n^2), after Carpentier and Mansard (RSS 2018), derived for a serial chain of
// revolute joints: with S_k the joint axis (spatial, base frame), Psi_dot_k = v_parent x S_k,
// Psi_ddot_k = a_parent x S_k + v_parent x Psi_dot_k, and the subtree composites I^C, B^C
// (B_i u = I_i (u x v_i) + v_i x* I_i u), h^C (momentum) and F (force) of body m = max(j, k):
//   j >= k:  d tau_j / d q_k  = S_j . (I^C_j Psi_ddot_k + Psi_dot_k x* h^C_j + B^C_j Psi_dot_k)
//   j <  k:  d tau_j / d q_k  = S_j . (S_k x* F_k + I^C_k Psi_ddot_k + Psi_dot_k x* h^C_k + B^C_k Psi_dot_k)
//   j >= k:  d tau_j / d qd_k = S_j . (2 I^C_j Psi_dot_k + B^C_j S_k + S_k x* h^C_j)
//   j <  k:  d tau_j / d qd_k = S_j . (2 I^C_k Psi_dot_k + B^C_k S_k + S_k x* h^C_k)
// Runs forward_kinematics (data frames are left at q).
// Failure: non-finite q, qd or qdd -> non_finite_input, both outputs 0.
template <typename S>
inline ModelStatus rnea_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                    const In<JointVec<S>>& qd, const In<JointVec<S>>& qdd,
                                    Mat<S, kJoints, kJoints>& dtau_dq, Mat<S, kJoints, kJoints>& dtau_dqd) noexcept {
  static_assert(std::is_floating_point_v<S>, "derivatives need a floating-point model scalar");
  using V6 = detail::V6<S>;
  using M6 = detail::M6<S>;
  if (!all_finite(q) || !all_finite(qd) || !all_finite(qdd)) {
    dtau_dq.setZero();
    dtau_dqd.setZero();
    return ModelStatus::non_finite_input;
  }
  forward_kinematics(model, data, q);
  auto& w = data.derivative.analytic;
  V6 v_prev = V6::Zero();
  V6 a_prev = V6::Zero();
  a_prev.template tail<3>() = -model.gravity;
  for (int k = 0; k < kJoints; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const Mat3<S>& r = data.frame_rotation[i + 1];
    const Vec3<S>& p = data.frame_position[i + 1];
    V6 axis;
    axis.template head<3>() = r.col(2);
    axis.template tail<3>() = p.cross(Vec3<S>(r.col(2)));
    const V6 psi_dot = detail::motion_cross(v_prev, axis);
    const V6 psi_ddot = detail::motion_cross(a_prev, axis) + detail::motion_cross(v_prev, psi_dot);
    w.axis[i] = axis;
    w.axis_dot[i] = psi_dot;
    w.axis_ddot[i] = psi_ddot;
    const V6 v = v_prev + axis * qd(k);
    const V6 a = a_prev + axis * qdd(k) + psi_dot * qd(k);
    // Body inertia in the base frame about the base origin.
    const BodyInertia<S>& b = model.body[i];
    const Vec3<S> rh = r * b.h;
    const Mat3<S> rir = r * b.inertia_origin * r.transpose();
    const S diag = S(2) * rh.dot(p) + b.mass * p.dot(p);
    Mat3<S> iw = rir - p * rh.transpose() - rh * p.transpose() - b.mass * (p * p.transpose());
    iw.diagonal().array() += diag;
    const Vec3<S> hw = rh + b.mass * p;
    M6 inertia;
    const Mat3<S> hx = detail::skew(hw);
    inertia.template block<3, 3>(0, 0) = iw;
    inertia.template block<3, 3>(0, 3) = hx;
    inertia.template block<3, 3>(3, 0) = hx.transpose();
    inertia.template block<3, 3>(3, 3) = b.mass * Mat3<S>::Identity();
    const V6 h = inertia * v;
    const V6 f = inertia * a + detail::force_cross(v, h);
    // B = -(A + A^T), A = I [v x],  [v x] = [[wx, 0], [vx, wx]].
    M6 vx = M6::Zero();
    const Mat3<S> wxm = detail::skew(Vec3<S>(v.template head<3>()));
    vx.template block<3, 3>(0, 0) = wxm;
    vx.template block<3, 3>(3, 3) = wxm;
    vx.template block<3, 3>(3, 0) = detail::skew(Vec3<S>(v.template tail<3>()));
    M6 amat;
    amat.noalias() = inertia * vx;
    w.inertia_c[i] = inertia;
    w.b_c[i] = -(amat + amat.transpose());
    w.momentum_c[i] = h;
    w.force_c[i] = f;
    v_prev = v;
    a_prev = a;
  }
  for (int k = kJoints - 2; k >= 0; --k) {
    const auto i = static_cast<std::size_t>(k);
    w.inertia_c[i] += w.inertia_c[i + 1];
    w.b_c[i] += w.b_c[i + 1];
    w.momentum_c[i] += w.momentum_c[i + 1];
    w.force_c[i] += w.force_c[i + 1];
  }
  for (int k = 0; k < kJoints; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const V6& sk = w.axis[i];
    const V6& pd = w.axis_dot[i];
    const V6& pdd = w.axis_ddot[i];
    // j < k: one 6-vector per k.
    const V6 yq = detail::force_cross(sk, w.force_c[i]) + w.inertia_c[i] * pdd +
                  detail::force_cross(pd, w.momentum_c[i]) + w.b_c[i] * pd;
    const V6 yqd = S(2) * (w.inertia_c[i] * pd) + w.b_c[i] * sk + detail::force_cross(sk, w.momentum_c[i]);
    for (int j = 0; j < k; ++j) {
      const V6& sj = w.axis[static_cast<std::size_t>(j)];
      dtau_dq(j, k) = sj.dot(yq);
      dtau_dqd(j, k) = sj.dot(yqd);
    }
    // j >= k
    for (int j = k; j < kJoints; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const V6& sj = w.axis[jj];
      const V6 alpha = w.inertia_c[jj] * sj;  // I^C symmetric: S_j . I^C x = alpha . x
      const V6 beta = w.b_c[jj] * sj;         // B^C symmetric
      const V6& hc = w.momentum_c[jj];
      dtau_dq(j, k) = alpha.dot(pdd) + detail::motion_cross(sj, pd).dot(hc) + beta.dot(pd);
      dtau_dqd(j, k) = S(2) * alpha.dot(pd) + beta.dot(sk) + detail::motion_cross(sj, sk).dot(hc);
    }
  }
  return ModelStatus::ok;
}

// The same derivatives by forward-mode automatic differentiation (14-direction dual numbers through the
// RNEA kernel): the independent cross-check of rnea_derivatives, and the slower alternative of the benchmark.
// Failure: non-finite q, qd or qdd -> non_finite_input, both outputs 0.
template <typename S>
inline ModelStatus rnea_derivatives_dual(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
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
