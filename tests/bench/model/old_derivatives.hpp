#pragma once
#include "retro/core/finite.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/kinematics.hpp"

// The previous aba_derivatives / rnea_derivatives (commit 5fe44ab), kept only as the same-run baseline of
// the rewrite in derivatives.hpp (bench_model, derivatives_callgrind): ABA, then the world-frame recursion
// with the 6x6 product I [v x] per body and alpha, beta recomputed per (j, k), then CRBA + Cholesky +
// 7 two-sided solves for M^-1. Double-only use; not part of the library.
namespace old_impl {
using namespace retro::model;
using retro::Mat;
using retro::Vec;
using retro::Vec3;
using retro::Mat3;
using retro::all_finite;
// The helpers as they were at 5fe44ab (derivatives.hpp now writes them out on the coefficients).
template <typename S>
inline Vec<S, 6> motion_cross(const Vec<S, 6>& a, const Vec<S, 6>& b) noexcept {
  Vec<S, 6> r;
  const Vec3<S> w = a.template head<3>(), v = a.template tail<3>();
  const Vec3<S> w2 = b.template head<3>(), v2 = b.template tail<3>();
  r.template head<3>() = w.cross(w2);
  r.template tail<3>() = w.cross(v2) + v.cross(w2);
  return r;
}
template <typename S>
inline Vec<S, 6> force_cross(const Vec<S, 6>& a, const Vec<S, 6>& f) noexcept {
  Vec<S, 6> r;
  const Vec3<S> w = a.template head<3>(), v = a.template tail<3>();
  const Vec3<S> n = f.template head<3>(), l = f.template tail<3>();
  r.template head<3>() = w.cross(n) + v.cross(l);
  r.template tail<3>() = w.cross(l);
  return r;
}
template <typename S>
inline ModelStatus old_rnea_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                    const In<JointVec<S>>& qd, const In<JointVec<S>>& qdd,
                                    Mat<S, kJoints, kJoints>& dtau_dq, Mat<S, kJoints, kJoints>& dtau_dqd) noexcept {
  static_assert(std::is_floating_point_v<S>, "derivatives need a floating-point model scalar");
  using V6 = retro::model::detail::V6<S>;
  using M6 = retro::model::detail::M6<S>;
  if (!all_finite(q) || !all_finite(qd) || !all_finite(qdd)) {
    dtau_dq.setZero();
    dtau_dqd.setZero();
    return ModelStatus::non_finite_input;
  }
  retro::model::forward_kinematics(model, data, q);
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
    const V6 psi_dot = old_impl::motion_cross(v_prev, axis);
    const V6 psi_ddot = old_impl::motion_cross(a_prev, axis) + old_impl::motion_cross(v_prev, psi_dot);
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
    const Mat3<S> hx = retro::model::detail::skew(hw);
    inertia.template block<3, 3>(0, 0) = iw;
    inertia.template block<3, 3>(0, 3) = hx;
    inertia.template block<3, 3>(3, 0) = hx.transpose();
    inertia.template block<3, 3>(3, 3) = b.mass * Mat3<S>::Identity();
    const V6 h = inertia * v;
    const V6 f = inertia * a + old_impl::force_cross(v, h);
    // B = -(A + A^T), A = I [v x],  [v x] = [[wx, 0], [vx, wx]].
    M6 vx = M6::Zero();
    const Mat3<S> wxm = retro::model::detail::skew(Vec3<S>(v.template head<3>()));
    vx.template block<3, 3>(0, 0) = wxm;
    vx.template block<3, 3>(3, 3) = wxm;
    vx.template block<3, 3>(3, 0) = retro::model::detail::skew(Vec3<S>(v.template tail<3>()));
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
    const V6 yq = old_impl::force_cross(sk, w.force_c[i]) + w.inertia_c[i] * pdd +
                  old_impl::force_cross(pd, w.momentum_c[i]) + w.b_c[i] * pd;
    const V6 yqd = S(2) * (w.inertia_c[i] * pd) + w.b_c[i] * sk + old_impl::force_cross(sk, w.momentum_c[i]);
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
      dtau_dq(j, k) = alpha.dot(pdd) + old_impl::motion_cross(sj, pd).dot(hc) + beta.dot(pd);
      dtau_dqd(j, k) = S(2) * alpha.dot(pd) + beta.dot(sk) + old_impl::motion_cross(sj, sk).dot(hc);
    }
  }
  return ModelStatus::ok;
}

template <typename S>
inline ModelStatus old_aba_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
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
  ModelStatus st = retro::model::aba(model, data, q, qd, tau, qdd);
  if (st != ModelStatus::ok) return fail(st);
  auto& ws = data.derivative;
  st = old_rnea_derivatives(model, data, q, qd, qdd, ws.dtau_dq, ws.dtau_dqd);
  if (st != ModelStatus::ok) return fail(st);
  st = retro::model::mass_matrix_cholesky(model, data, q, data.mass_matrix_cholesky_factor);
  if (st != ModelStatus::ok) return fail(st);
  const Mat<S, kJoints, kJoints>& l = data.mass_matrix_cholesky_factor;
  ws.minv.setIdentity();
  retro::model::cholesky_solve_in_place(l, ws.minv);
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
}  // namespace old_impl
