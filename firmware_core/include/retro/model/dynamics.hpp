#pragma once
// Rigid-body dynamics of the arm: tau = M(q) qdd + C(q, qd) qd + g(q)   (friction separate, friction.hpp).
//
//   rnea             inverse dynamics (recursive Newton-Euler, link frames), gravity included
//   gravity_torque   g(q): the torque that holds the arm still (= rnea(q, 0, 0))
//   coriolis_torque  C(q, qd) qd (= rnea(q, qd, 0) without gravity)
//   crba             M(q) (composite rigid body algorithm), symmetric positive definite
//   mass_matrix_cholesky, forward_dynamics_crba   M = L L^T and qdd by solving with M (cross-check)
//   aba              forward dynamics (articulated body algorithm), no friction
//   kinetic_energy, potential_energy            for conservation checks
//
// Gravity: model.gravity (base frame, m/s^2), entering as a fictitious upward base acceleration.
// Failure mode (all): a non-finite input returns ModelStatus::non_finite_input and writes zeros to the
// explicit outputs (the identity for M and its factor).
#include <array>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/spatial.hpp"

namespace retro::model {

namespace detail {

// Recursive Newton-Euler in link frames. kGravity / kVelocity / kAcceleration switch the terms on, so
// the gravity and Coriolis vectors skip the work they do not need. MS: model scalar, S: state scalar.
template <bool kGravity, bool kVelocity, bool kAcceleration, typename MS, typename S>
inline void rnea_kernel(const ArmModel<MS>& model, RneaScratch<S, MS>& w, const JointVec<S>& q,
                        const JointVec<S>& qd, const JointVec<S>& qdd, JointVec<S>& tau) noexcept {
  constexpr bool kMoving = kVelocity || kAcceleration;
  Vec3<S> om = Vec3<S>::Zero();   // angular velocity, rad/s
  Vec3<S> omd = Vec3<S>::Zero();  // angular acceleration, rad/s^2
  Vec3<S> acc = Vec3<S>::Zero();  // linear acceleration of the origin, m/s^2 (gravity as base acceleration)
  if constexpr (kGravity) acc = Vec3<S>(S(-model.gravity(0)), S(-model.gravity(1)), S(-model.gravity(2)));
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const DhRow<MS>& row = model.dh[k];
    const JointRotation<S, MS> r = joint_rotation<S, MS>(row, q(i));
    w.rotation[k] = r;
    const BodyInertia<MS>& b = model.body[k];
    if constexpr (kMoving) {
      if (i > 0) {
        const Vec3<MS> p = joint_translation<S, MS>(row);
        const Vec3<S> ap = acc + cross<S>(omd, p) + cross<S>(om, cross<S>(om, p));
        acc = rot_t(r, ap);
      } else {
        acc = rot_t(r, acc);
      }
      const Vec3<S> wc = rot_t(r, om);
      omd = rot_t(r, omd);
      if constexpr (kVelocity) {
        omd(0) += wc(1) * qd(i);
        omd(1) -= wc(0) * qd(i);
        om = wc;
        om(2) += qd(i);
      } else {
        om = wc;
      }
      if constexpr (kAcceleration) omd(2) += qdd(i);
      // f = m a + wd x h + w x (w x h);  n = I wd + w x (I w) + h x a
      const Vec3<S> iw = mul(b.inertia_origin, om);
      const Vec3<S> wh = cross<S>(om, b.h);
      w.force[k] = b.mass * acc + cross<S>(omd, b.h) + cross<S>(om, wh);
      w.moment[k] = mul(b.inertia_origin, omd) + cross<S>(om, iw) + cross<S>(b.h, acc);
    } else {
      acc = rot_t(r, acc);
      w.force[k] = b.mass * acc;
      w.moment[k] = cross<S>(b.h, acc);
    }
  }
  Vec3<S> f = w.force[kJoints - 1];
  Vec3<S> n = w.moment[kJoints - 1];
  for (int i = kJoints - 1; i >= 0; --i) {
    tau(i) = n(2);
    if (i == 0) break;
    const auto k = static_cast<std::size_t>(i);
    const JointRotation<S, MS>& r = w.rotation[k];
    const Vec3<MS> p = joint_translation<S, MS>(model.dh[k]);
    const Vec3<S> rf = rot(r, f);
    n = w.moment[k - 1] + rot(r, n) + cross<S>(p, rf);
    f = w.force[k - 1] + rf;
  }
}

}  // namespace detail

// Inverse dynamics: tau = M qdd + C qd + g (N m), no friction.
// Failure: non-finite q, qd or qdd -> non_finite_input, tau = 0.
template <typename S>
inline ModelStatus rnea(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q, const In<JointVec<S>>& qd,
                        const In<JointVec<S>>& qdd, JointVec<S>& tau) noexcept {
  if (!all_finite(q) || !all_finite(qd) || !all_finite(qdd)) {
    tau.setZero();
    return ModelStatus::non_finite_input;
  }
  detail::rnea_kernel<true, true, true>(model, data.rnea, q, qd, qdd, tau);
  return ModelStatus::ok;
}

// Gravity torque g(q) (N m): the joint torque that holds the arm still at q.
// Failure: non-finite q -> non_finite_input, g = 0.
template <typename S>
inline ModelStatus gravity_torque(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                  JointVec<S>& g) noexcept {
  if (!all_finite(q)) {
    g.setZero();
    return ModelStatus::non_finite_input;
  }
  detail::rnea_kernel<true, false, false>(model, data.rnea, q, q, q, g);
  return ModelStatus::ok;
}

// Coriolis and centrifugal torque C(q, qd) qd (N m). Failure: non-finite q or qd -> non_finite_input, c = 0.
template <typename S>
inline ModelStatus coriolis_torque(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                   const In<JointVec<S>>& qd, JointVec<S>& c) noexcept {
  if (!all_finite(q) || !all_finite(qd)) {
    c.setZero();
    return ModelStatus::non_finite_input;
  }
  detail::rnea_kernel<false, true, false>(model, data.rnea, q, qd, qd, c);
  return ModelStatus::ok;
}

// Joint-space mass matrix M(q) (kg m^2), full symmetric matrix; also copied to data.mass_matrix.
// Failure: non-finite q -> non_finite_input, M = identity.
template <typename S>
inline ModelStatus crba(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                        Mat<S, kJoints, kJoints>& mass) noexcept {
  if (!all_finite(q)) {
    mass.setIdentity();
    data.mass_matrix.setIdentity();
    return ModelStatus::non_finite_input;
  }
  auto& rotations = data.aba.rotation;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    rotations[k] = detail::joint_rotation<S, S>(model.dh[k], q(i));
    data.composite_mass[k] = model.body[k].mass;
    data.composite_h[k] = model.body[k].h;
    data.composite_inertia[k] = model.body[k].inertia_origin;
  }
  for (int i = kJoints - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3<S>& h = data.composite_h[k];
    const Mat3<S>& inertia = data.composite_inertia[k];
    mass(i, i) = inertia(2, 2);
    // Force of a unit rotation of joint i on the composite body: f = z x h, n = I z.
    Vec3<S> f(-h(1), h(0), S(0));
    Vec3<S> n = inertia.col(2);
    for (int j = i; j > 0; --j) {
      const auto kj = static_cast<std::size_t>(j);
      const Vec3<S> p = detail::joint_translation<S, S>(model.dh[kj]);
      const Vec3<S> rf = detail::rot(rotations[kj], f);
      n = detail::rot(rotations[kj], n) + detail::cross<S>(p, rf);
      f = rf;
      mass(i, j - 1) = n(2);
      mass(j - 1, i) = n(2);
    }
    if (i > 0) {
      // Composite of i into its parent: h' = R h + m p, I' = R I R^T + 2 (Rh.p) 1 - p (Rh)^T - Rh p^T
      //                                                   + m ((p.p) 1 - p p^T).
      const auto& r = rotations[k];
      const Vec3<S> p = detail::joint_translation<S, S>(model.dh[k]);
      const S m = data.composite_mass[k];
      const Vec3<S> rh = detail::rot(r, h);
      Mat3<S> ri;  // R I
      for (int c = 0; c < 3; ++c) ri.col(c) = detail::rot(r, Vec3<S>(inertia.col(c)));
      Mat3<S> rir;  // R (R I)^T = R I R^T (I symmetric)
      for (int c = 0; c < 3; ++c) rir.col(c) = detail::rot(r, Vec3<S>(ri.row(c).transpose()));
      const S diag = S(2) * rh.dot(p) + m * p.dot(p);
      Mat3<S> shift = -(p * rh.transpose()) - rh * p.transpose() - m * (p * p.transpose());
      shift.diagonal().array() += diag;
      data.composite_mass[k - 1] += m;
      data.composite_h[k - 1] += rh + m * p;
      data.composite_inertia[k - 1] += rir + shift;
    }
  }
  data.mass_matrix = mass;
  return ModelStatus::ok;
}

// Cholesky factor L (lower triangular, M = L L^T) of a symmetric matrix; also stored in
// data.mass_matrix_cholesky_factor by forward_dynamics_crba.
// Failure: a non-positive pivot or non-finite entry -> not_positive_definite, L = identity.
template <typename S, int N>
inline ModelStatus cholesky(const Mat<S, N, N>& a, Mat<S, N, N>& l) noexcept {
  static_assert(is_fixed_dimension<N>, "fixed size only");
  if (!all_finite(a)) {
    l.setIdentity();
    return ModelStatus::not_positive_definite;
  }
  l.setZero();
  for (int j = 0; j < N; ++j) {
    S d = a(j, j);
    for (int k = 0; k < j; ++k) d -= l(j, k) * l(j, k);
    if (!(d > S(0))) {
      l.setIdentity();
      return ModelStatus::not_positive_definite;
    }
    using std::sqrt;
    const S ljj = sqrt(d);
    l(j, j) = ljj;
    const S inv = S(1) / ljj;
    for (int i = j + 1; i < N; ++i) {
      S s = a(i, j);
      for (int k = 0; k < j; ++k) s -= l(i, k) * l(j, k);
      l(i, j) = s * inv;
    }
  }
  return ModelStatus::ok;
}

// Solves L L^T x = b in place (b becomes x), for NC right-hand sides.
template <typename S, int N, int NC>
inline void cholesky_solve_in_place(const Mat<S, N, N>& l, Mat<S, N, NC>& b) noexcept {
  for (int c = 0; c < NC; ++c) {
    for (int i = 0; i < N; ++i) {
      S s = b(i, c);
      for (int k = 0; k < i; ++k) s -= l(i, k) * b(k, c);
      b(i, c) = s / l(i, i);
    }
    for (int i = N - 1; i >= 0; --i) {
      S s = b(i, c);
      for (int k = i + 1; k < N; ++k) s -= l(k, i) * b(k, c);
      b(i, c) = s / l(i, i);
    }
  }
}

// Cholesky factor of M(q): runs crba, stores M in data.mass_matrix and L in data.mass_matrix_cholesky_factor.
// Failure: non-finite q -> non_finite_input (L = identity); not_positive_definite cannot happen for a
// physical model but is reported (L = identity).
template <typename S>
inline ModelStatus mass_matrix_cholesky(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                        Mat<S, kJoints, kJoints>& l) noexcept {
  const ModelStatus st = crba(model, data, q, data.mass_matrix);
  if (st != ModelStatus::ok) {
    l.setIdentity();
    data.mass_matrix_cholesky_factor.setIdentity();
    return st;
  }
  const ModelStatus sc = cholesky(data.mass_matrix, l);
  data.mass_matrix_cholesky_factor = l;
  return sc;
}

// Forward dynamics by solving M qdd = tau - C qd - g (cross-check of aba; slower). No friction.
// Failure: non-finite input -> non_finite_input, qdd = 0; not_positive_definite -> qdd = 0.
template <typename S>
inline ModelStatus forward_dynamics_crba(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                         const In<JointVec<S>>& qd, const In<JointVec<S>>& tau, JointVec<S>& qdd) noexcept {
  if (!all_finite(q) || !all_finite(qd) || !all_finite(tau)) {
    qdd.setZero();
    return ModelStatus::non_finite_input;
  }
  Mat<S, kJoints, kJoints> l;
  const ModelStatus st = mass_matrix_cholesky(model, data, q, l);
  if (st != ModelStatus::ok) {
    qdd.setZero();
    return st;
  }
  data.tmp_a.setZero();
  detail::rnea_kernel<true, true, false>(model, data.rnea, q, qd, data.tmp_a, data.tmp_b);
  qdd = tau - data.tmp_b;
  cholesky_solve_in_place(l, qdd);
  return ModelStatus::ok;
}

// Forward dynamics by the articulated body algorithm: qdd such that rnea(q, qd, qdd) = tau. No friction.
// Failure: non-finite q, qd or tau -> non_finite_input, qdd = 0.
template <typename S>
inline ModelStatus aba(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q, const In<JointVec<S>>& qd,
                       const In<JointVec<S>>& tau, JointVec<S>& qdd) noexcept {
  if (!all_finite(q) || !all_finite(qd) || !all_finite(tau)) {
    qdd.setZero();
    return ModelStatus::non_finite_input;
  }
  auto& ws = data.aba;
  // Pass 1 (outward): velocities, bias accelerations c_i, bias forces pA_i, IA_i = body inertia.
  Vec3<S> om = Vec3<S>::Zero();
  Vec3<S> vel = Vec3<S>::Zero();
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto& row = model.dh[k];
    const auto r = detail::joint_rotation<S, S>(row, q(i));
    ws.rotation[k] = r;
    const Vec3<S> p = detail::joint_translation<S, S>(row);
    vel = detail::rot_t(r, Vec3<S>(vel + om.cross(p)));
    om = detail::rot_t(r, om);
    om(2) += qd(i);
    // c = v x (z qd): angular w x z qd, linear v x z qd  (x z = (y, -x, 0)).
    Vec<S, 6>& c = ws.bias_acceleration[k];
    c << om(1) * qd(i), -om(0) * qd(i), S(0), vel(1) * qd(i), -vel(0) * qd(i), S(0);
    const BodyInertia<S>& b = model.body[k];
    // I v = [I_o w + h x v; m v - h x w];  pA = v x* (I v) = [w x n + v x f; w x f].
    const Vec3<S> n = b.inertia_origin * om + b.h.cross(vel);
    const Vec3<S> f = b.mass * vel - b.h.cross(om);
    ws.bias_force[k].template head<3>() = om.cross(n) + vel.cross(f);
    ws.bias_force[k].template tail<3>() = om.cross(f);
    ws.articulated_inertia[k] = b.spatial;
  }
  // Pass 2 (inward): articulated inertias and bias forces.
  for (int i = kJoints - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    Mat<S, 6, 6>& ia = ws.articulated_inertia[k];
    Vec<S, 6>& pa = ws.bias_force[k];
    const Vec<S, 6> u = ia.col(2);
    const S d_inv = S(1) / u(2);
    const S us = tau(i) - pa(2);
    ws.u_vector[k] = u;
    ws.d_inv[k] = d_inv;
    ws.u_scalar[k] = us;
    if (i == 0) break;
    Mat<S, 6, 6> iaa = ia;
    iaa.noalias() -= (d_inv * u) * u.transpose();
    Vec<S, 6> paa = pa;
    paa.noalias() += iaa * ws.bias_acceleration[k];
    paa += (us * d_inv) * u;
    // To the parent: X^T Ia X with X^T = [[R, P R], [0, R]], P = [p]x.
    const auto& r = ws.rotation[k];
    const Mat3<S> rm = detail::rot_matrix(r);
    const Vec3<S> p = detail::joint_translation<S, S>(model.dh[k]);
    const Mat3<S> px = detail::skew(p);
    const Mat3<S> a1 = rm * iaa.template block<3, 3>(0, 0) * rm.transpose();
    const Mat3<S> b1 = rm * iaa.template block<3, 3>(0, 3) * rm.transpose();
    const Mat3<S> c1 = rm * iaa.template block<3, 3>(3, 3) * rm.transpose();
    const Mat3<S> b2 = b1 + px * c1;
    const Mat3<S> pb = px * b1.transpose();
    const Mat3<S> a2 = a1 + pb + pb.transpose() - px * c1 * px;
    Mat<S, 6, 6>& ip = ws.articulated_inertia[k - 1];
    ip.template block<3, 3>(0, 0) += a2;
    ip.template block<3, 3>(0, 3) += b2;
    ip.template block<3, 3>(3, 0) += b2.transpose();
    ip.template block<3, 3>(3, 3) += c1;
    const Vec3<S> rf = detail::rot(r, Vec3<S>(paa.template tail<3>()));
    const Vec3<S> rn = detail::rot(r, Vec3<S>(paa.template head<3>()));
    ws.bias_force[k - 1].template head<3>() += rn + p.cross(rf);
    ws.bias_force[k - 1].template tail<3>() += rf;
  }
  // Pass 3 (outward): accelerations. Base spatial acceleration [0; -g].
  Vec3<S> alpha = Vec3<S>::Zero();
  Vec3<S> acc = -model.gravity;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto& r = ws.rotation[k];
    const Vec3<S> p = detail::joint_translation<S, S>(model.dh[k]);
    acc = detail::rot_t(r, Vec3<S>(acc + alpha.cross(p)));
    alpha = detail::rot_t(r, alpha);
    const Vec<S, 6>& c = ws.bias_acceleration[k];
    alpha += c.template head<3>();
    acc += c.template tail<3>();
    const Vec<S, 6>& u = ws.u_vector[k];
    const S ua = u.template head<3>().dot(alpha) + u.template tail<3>().dot(acc);
    const S qddi = (ws.u_scalar[k] - ua) * ws.d_inv[k];
    qdd(i) = qddi;
    alpha(2) += qddi;
  }
  return ModelStatus::ok;
}

// Kinetic energy 0.5 qd^T M(q) qd (J). Failure: non-finite input -> non_finite_input, energy 0.
template <typename S>
inline ModelStatus kinetic_energy(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                  const In<JointVec<S>>& qd, S& energy) noexcept {
  energy = S(0);
  if (!all_finite(qd)) return ModelStatus::non_finite_input;
  const ModelStatus st = crba(model, data, q, data.mass_matrix);
  if (st != ModelStatus::ok) return st;
  energy = S(0.5) * qd.dot(data.mass_matrix * qd);
  return ModelStatus::ok;
}

// Potential energy -sum m_i g . c_i (J, zero at the base origin), with the composite link 7.
// Runs forward_kinematics. Failure: non-finite q -> non_finite_input, energy 0.
template <typename S>
inline ModelStatus potential_energy(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                    S& energy) noexcept {
  energy = S(0);
  const ModelStatus st = forward_kinematics(model, data, q);
  if (st != ModelStatus::ok) return st;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i + 1);
    const BodyInertia<S>& b = model.body[static_cast<std::size_t>(i)];
    // m c_world = m p + R h
    const Vec3<S> mc = b.mass * data.frame_position[k] + data.frame_rotation[k] * b.h;
    energy -= model.gravity.dot(mc);
  }
  return ModelStatus::ok;
}
}  // namespace retro::model
