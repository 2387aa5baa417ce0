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
//   qdd = FD(q, qd, tau)  =>  d qdd / d x = -M^{-1} d RNEA(q, qd, qdd) / d x   (x = q, qd),
//                             d qdd / d tau = M^{-1}.
// One base-frame recursion (detail::analytic_derivatives) serves both. For forward dynamics it runs with
// qdd = 0 first: its bias forces give C qd + g, so with M from the CRBA qdd and M^{-1} share one
// Cholesky factor and no separate ABA or RNEA pass is run; the qdd-dependent terms are then added
// (they are linear in qdd).
// The derivatives are exact to rounding (no step size), allocation-free and deterministic. The
// forward-mode alternative (14-direction dual numbers through the RNEA kernel) is kept as
// rnea_derivatives_dual: it is the independent cross-check in the tests and was several times slower.
#include <array>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/dual.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/spatial.hpp"

namespace retro::model {

namespace detail {
template <typename S>
using V6 = Vec<S, 6>;
template <typename S>
using M6 = Mat<S, 6, 6>;

// Spatial motion cross product [w; v] x [w2; v2] = [w x w2; w x v2 + v x w2].
// Written out on the coefficients, not as Eigen cross products of head/tail blocks: in large translation
// units (bench_model, derivatives_callgrind) GCC reaches --param inline-unit-growth and leaves each
// Eigen cross a call; written out, it is one call at worst (callgrind: 24.9k -> 20.1k instructions per
// rnea_derivatives there, 16.5k -> 16.0k where everything inlines).
template <typename S>
RETRO_MODEL_INLINE V6<S> motion_cross(const V6<S>& a, const V6<S>& b) noexcept {
  V6<S> r;
  r(0) = a(1) * b(2) - a(2) * b(1);
  r(1) = a(2) * b(0) - a(0) * b(2);
  r(2) = a(0) * b(1) - a(1) * b(0);
  r(3) = a(1) * b(5) - a(2) * b(4) + a(4) * b(2) - a(5) * b(1);
  r(4) = a(2) * b(3) - a(0) * b(5) + a(5) * b(0) - a(3) * b(2);
  r(5) = a(0) * b(4) - a(1) * b(3) + a(3) * b(1) - a(4) * b(0);
  return r;
}
// Spatial force cross product [w; v] x* [n; f] = [w x n + v x f; w x f] (written out, as above).
template <typename S>
RETRO_MODEL_INLINE V6<S> force_cross(const V6<S>& a, const V6<S>& f) noexcept {
  V6<S> r;
  r(0) = a(1) * f(2) - a(2) * f(1) + a(4) * f(5) - a(5) * f(4);
  r(1) = a(2) * f(0) - a(0) * f(2) + a(5) * f(3) - a(3) * f(5);
  r(2) = a(0) * f(1) - a(1) * f(0) + a(3) * f(4) - a(4) * f(3);
  r(3) = a(1) * f(5) - a(2) * f(4);
  r(4) = a(2) * f(3) - a(0) * f(5);
  r(5) = a(0) * f(4) - a(1) * f(3);
  return r;
}

// The base-frame recursion behind rnea_derivatives (kForward = false: qdd is an input) and
// aba_derivatives (kForward = true: qdd is solved from tau here and returned; M, its Cholesky factor
// and M^{-1} are left in data.mass_matrix, data.mass_matrix_cholesky_factor and
// data.derivative.minv). Inputs must be finite (the callers check). Formulas: see rnea_derivatives.
// x is qdd (kForward = false) or tau (kForward = true); qdd is only written in the forward case.
// Returns not_positive_definite only from the Cholesky factor of the forward case.
template <bool kForward, typename S>
inline ModelStatus analytic_derivatives(const ArmModel<S>& model, ArmData<S>& data, const JointVec<S>& q,
                                        const JointVec<S>& qd, const JointVec<S>& x, JointVec<S>& qdd,
                                        Mat<S, kJoints, kJoints>& dtau_dq, Mat<S, kJoints, kJoints>& dtau_dqd) noexcept {
  using V6 = detail::V6<S>;
  using std::size_t;
  // The joint rotations once, for the kinematics here and the CRBA of the forward case.
  detail::joint_rotations(model, q, data.aba.rotation);
  detail::forward_kinematics_kernel(model, data, [&](std::size_t k) { return data.aba.rotation[k]; });
  auto& w = data.derivative.analytic;
  // Pass 1 (outward): axes, their derivatives, body inertias, momenta and forces in the base frame.
  // In the forward case the accelerations exclude qdd (not known yet); pass 3 adds its terms.
  V6 v_prev = V6::Zero();
  V6 a_prev = V6::Zero();
  a_prev.template tail<3>() = -model.gravity;
  for (int k = 0; k < kJoints; ++k) {
    const auto i = static_cast<size_t>(k);
    const Mat3<S>& r = data.frame_rotation[i + 1];
    const Vec3<S>& p = data.frame_position[i + 1];
    V6 axis;
    const Vec3<S> z = r.col(2);
    axis.template head<3>() = z;
    axis.template tail<3>() = cross<S>(p, z);
    const V6 psi_dot = motion_cross(v_prev, axis);
    w.axis[i] = axis;
    w.axis_dot[i] = psi_dot;
    w.axis_ddot[i] = motion_cross(a_prev, axis) + motion_cross(v_prev, psi_dot);
    const V6 v = v_prev + axis * qd(k);
    V6 a = a_prev + psi_dot * qd(k);
    if constexpr (!kForward) a += axis * x(k);
    // Body inertia about the base origin, base axes: mass m, first moment c = m p + R h, rotational
    // inertia J = R I_o R^T + 2 (Rh.p) 1 - p (Rh)^T - Rh p^T + m ((p.p) 1 - p p^T).
    const BodyInertia<S>& b = model.body[i];
    const S m = b.mass;
    const Vec3<S> rh = r * b.h;
    const Mat3<S> rir = r * b.inertia_origin * r.transpose();
    Mat3<S> jw = rir - p * rh.transpose() - rh * p.transpose() - m * (p * p.transpose());
    jw.diagonal().array() += S(2) * rh.dot(p) + m * p.dot(p);
    const Vec3<S> c = rh + m * p;
    const Vec3<S> om = v.template head<3>(), vl = v.template tail<3>();
    // I u = [J u_w + c x u_v; m u_v - c x u_w], written out because I is structured.
    V6 h;
    h.template head<3>() = jw * om + cross<S>(c, vl);
    h.template tail<3>() = m * vl - cross<S>(c, om);
    V6 f;
    const Vec3<S> aw = a.template head<3>(), al = a.template tail<3>();
    f.template head<3>() = jw * aw + cross<S>(c, al);
    f.template tail<3>() = m * al - cross<S>(c, aw);
    f += force_cross(v, h);
    M6<S>& ic = w.inertia_c[i];
    const Mat3<S> cx = skew(c);
    ic.template block<3, 3>(0, 0) = jw;
    ic.template block<3, 3>(0, 3) = cx;
    ic.template block<3, 3>(3, 0) = cx.transpose();
    ic.template block<3, 3>(3, 3) = m * Mat3<S>::Identity();
    // B = -(I [v x] + (I [v x])^T) in closed form (instead of the 6x6 product): with W = [w]x,
    // V = [v_lin]x, C = [c]x the angular block is -(J W - W J) - (C V + V C), the off-diagonal blocks
    // are +-[h_lin]x (h_lin = m v_lin - c x w, the linear momentum) and the linear block is 0.
    // J W - W J = X + X^T with X = J W, whose row r is (row r of J) x w.
    Mat3<S> jx;
    for (int row = 0; row < 3; ++row) jx.row(row) = cross<S>(Vec3<S>(jw.row(row).transpose()), om).transpose();
    Mat3<S> b11 = -(jx + jx.transpose()) - vl * c.transpose() - c * vl.transpose();
    b11.diagonal().array() += S(2) * c.dot(vl);
    const Mat3<S> hx = skew(Vec3<S>(h.template tail<3>()));
    M6<S>& bc = w.b_c[i];
    bc.template block<3, 3>(0, 0) = b11;
    bc.template block<3, 3>(0, 3) = hx;
    bc.template block<3, 3>(3, 0) = -hx;
    bc.template block<3, 3>(3, 3).setZero();
    w.momentum_c[i] = h;
    w.force_c[i] = f;
    v_prev = v;
    a_prev = a;
  }
  // Pass 2 (inward): composites of the subtree (all in the same frame, so plain sums).
  for (int k = kJoints - 2; k >= 0; --k) {
    const auto i = static_cast<size_t>(k);
    w.inertia_c[i] += w.inertia_c[i + 1];
    w.b_c[i] += w.b_c[i + 1];
    w.momentum_c[i] += w.momentum_c[i + 1];
    w.force_c[i] += w.force_c[i + 1];
  }
  std::array<V6, kJoints> alpha;  // I^C_k S_k
  for (int k = 0; k < kJoints; ++k) {
    const auto i = static_cast<size_t>(k);
    alpha[i].noalias() = w.inertia_c[i] * w.axis[i];
  }
  if constexpr (kForward) {
    // M by the link-frame CRBA, not as S_j . I^C_k S_k from the composites above: those are about the
    // base origin, and in float the distal entries (~0.01 kg m^2) cancel from terms m |p|^2 ~ 1, which
    // cost a factor 30 in d qdd / d tau (1e-6 -> 3e-5 scaled at the embedded test's state). The bias
    // torque C qd + g = S_k . F^C_k at qdd = 0 keeps the base-frame forces (no such loss measured).
    Mat<S, kJoints, kJoints>& mass = data.mass_matrix;
    detail::crba_kernel(model, data, data.aba.rotation, mass);
    JointVec<S> rhs;
    for (int k = 0; k < kJoints; ++k) {
      const auto i = static_cast<size_t>(k);
      rhs(k) = x(k) - w.axis[i].dot(w.force_c[i]);
    }
    Mat<S, kJoints, kJoints>& l = data.mass_matrix_cholesky_factor;
    const ModelStatus st = cholesky(mass, l);
    if (st != ModelStatus::ok) return st;
    // M^{-1} = L^{-T} L^{-1}: inverting the triangle once is cheaper than 7 two-sided solves, and the
    // product is exactly symmetric.
    Mat<S, kJoints, kJoints> linv = Mat<S, kJoints, kJoints>::Zero();
    for (int j = 0; j < kJoints; ++j) {
      linv(j, j) = S(1) / l(j, j);
      for (int i = j + 1; i < kJoints; ++i) {
        S s = S(0);
        for (int k = j; k < i; ++k) s -= l(i, k) * linv(k, j);
        linv(i, j) = s / l(i, i);
      }
    }
    Mat<S, kJoints, kJoints>& minv = data.derivative.minv;
    for (int i = 0; i < kJoints; ++i)
      for (int j = i; j < kJoints; ++j) {
        S s = S(0);
        for (int k = j; k < kJoints; ++k) s += linv(k, i) * linv(k, j);
        minv(i, j) = s;
        minv(j, i) = s;
      }
    qdd.noalias() = minv * rhs;
    // Pass 3: the qdd terms. a_i gains da_i = sum_{j <= i} S_j qdd_j, so F^C_k gains
    // sum_{i >= k} I_i da_i = I^C_k da_{k-1} + sum_{j >= k} qdd_j I^C_j S_j, and Psi_ddot_k gains
    // da_{k-1} x S_k.
    V6 g = V6::Zero();
    for (int k = kJoints - 1; k >= 0; --k) {
      const auto i = static_cast<size_t>(k);
      g += qdd(k) * alpha[i];
      w.force_c[i] += g;
    }
    V6 da = V6::Zero();
    for (int k = 1; k < kJoints; ++k) {
      const auto i = static_cast<size_t>(k);
      da += w.axis[i - 1] * qdd(k - 1);
      w.axis_ddot[i] += motion_cross(da, w.axis[i]);
      w.force_c[i].noalias() += w.inertia_c[i] * da;
    }
  }
  // The derivative columns. With alpha_j = I^C_j S_j, beta_j = B^C_j S_j, eta_j = S_j x* h^C_j and
  // c_j = beta_j - eta_j the j >= k entries are alpha_j . Psi_ddot_k + c_j . Psi_dot_k and
  // 2 alpha_j . Psi_dot_k + c_j . S_k ((a x b) . f = -b . (a x* f) moved the cross products onto j).
  // Inward, so c_j (j > k) is ready when column k needs it.
  std::array<V6, kJoints> cvec;
  for (int k = kJoints - 1; k >= 0; --k) {
    const auto i = static_cast<size_t>(k);
    const V6& sk = w.axis[i];
    const V6& pd = w.axis_dot[i];
    const V6& pdd = w.axis_ddot[i];
    const V6 beta = w.b_c[i] * sk;
    const V6 eta = force_cross(sk, w.momentum_c[i]);
    cvec[i] = beta - eta;
    // j < k: S_j . y with one 6-vector y per column.
    const V6 yq = force_cross(sk, w.force_c[i]) + w.inertia_c[i] * pdd + force_cross(pd, w.momentum_c[i]) +
                  w.b_c[i] * pd;
    const V6 yqd = S(2) * (w.inertia_c[i] * pd) + beta + eta;
    for (int j = 0; j < k; ++j) {
      const V6& sj = w.axis[static_cast<size_t>(j)];
      dtau_dq(j, k) = sj.dot(yq);
      dtau_dqd(j, k) = sj.dot(yqd);
    }
    for (int j = k; j < kJoints; ++j) {
      const auto jj = static_cast<size_t>(j);
      dtau_dq(j, k) = alpha[jj].dot(pdd) + cvec[jj].dot(pd);
      dtau_dqd(j, k) = S(2) * alpha[jj].dot(pd) + cvec[jj].dot(sk);
    }
  }
  return ModelStatus::ok;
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
  if (!all_finite(q) || !all_finite(qd) || !all_finite(qdd)) {
    dtau_dq.setZero();
    dtau_dqd.setZero();
    return ModelStatus::non_finite_input;
  }
  JointVec<S> unused;
  (void)detail::analytic_derivatives<false>(model, data, q, qd, qdd, unused, dtau_dq, dtau_dqd);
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
// d qdd / d tau = M^{-1} (1 / (kg m^2)). qdd itself comes from the same factorisation (M qdd = tau - C qd
// - g, equal to aba's to rounding). Runs forward_kinematics and leaves M in data.mass_matrix and its
// Cholesky factor in data.mass_matrix_cholesky_factor (as mass_matrix_cholesky does).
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
  if (!all_finite(q) || !all_finite(qd) || !all_finite(tau)) return fail(ModelStatus::non_finite_input);
  auto& ws = data.derivative;
  JointVec<S> qdd;
  const ModelStatus st = detail::analytic_derivatives<true>(model, data, q, qd, tau, qdd, ws.dtau_dq, ws.dtau_dqd);
  if (st != ModelStatus::ok) return fail(st);
  dqdd_dtau = ws.minv;
  dqdd_dq.noalias() = -ws.minv * ws.dtau_dq;
  dqdd_dqd.noalias() = -ws.minv * ws.dtau_dqd;
  return ModelStatus::ok;
}

}  // namespace retro::model
