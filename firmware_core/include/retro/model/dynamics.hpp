#pragma once
// Rigid-body dynamics of the arm: tau = M(q) qdd + C(q, qd) qd + g(q)   (friction separate, friction.hpp).
//
//   rnea             inverse dynamics (recursive Newton-Euler, link frames), gravity included
//   gravity_torque   g(q): the torque that holds the arm still (= rnea(q, 0, 0))
//   coriolis_torque  C(q, qd) qd (= rnea(q, qd, 0) without gravity)
//   crba             M(q) (composite rigid body algorithm), symmetric positive definite
//   mass_matrix_cholesky, forward_dynamics_crba   M = L L^T and qdd by solving with M (cross-check)
//   aba              forward dynamics (articulated body algorithm), no friction
//   aba_with_kinematics  aba and forward_kinematics at the same q, the joint rotations shared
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

namespace detail {
template <typename S>
inline void crba_kernel(const ArmModel<S>& model, ArmData<S>& data,
                        const std::array<JointRotation<S, S>, kJoints>& rotations, Mat<S, kJoints, kJoints>& mass) noexcept;
}  // namespace detail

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
  detail::joint_rotations(model, q, data.aba.rotation);
  detail::crba_kernel(model, data, data.aba.rotation, mass);
  return ModelStatus::ok;
}

namespace detail {
// crba from the joint rotations (finite); M into `mass` and data.mass_matrix.
template <typename S>
inline void crba_kernel(const ArmModel<S>& model, ArmData<S>& data,
                        const std::array<JointRotation<S, S>, kJoints>& rotations, Mat<S, kJoints, kJoints>& mass) noexcept {
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Mat3<S>& io = model.body[k].inertia_origin;
    data.composite_mass[k] = model.body[k].mass;
    data.composite_h[k] = model.body[k].h;
    data.composite_inertia[k] = Sym3<S>{io(0, 0), io(1, 0), io(2, 0), io(1, 1), io(2, 1), io(2, 2)};
  }
  // Column i of M is the force of a unit rotation of joint i on composite body i (f = z x h, n = I z),
  // carried inward joint by joint: M(i, j - 1) is its z moment in frame j - 1. All columns are carried
  // together, one lane per column (lane i joins at joint i; the lanes not yet joined hold zeros), so
  // each joint's transform is a few packet operations instead of one short dependent chain per
  // column. The lower triangle is written column by column, then mirrored.
  using Lanes = Eigen::Array<S, 8, 1>;
  Lanes n0 = Lanes::Zero(), n1 = Lanes::Zero(), n2 = Lanes::Zero();
  Lanes f0 = Lanes::Zero(), f1 = Lanes::Zero(), f2 = Lanes::Zero();
  for (int i = kJoints - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3<S>& h = data.composite_h[k];
    const Sym3<S>& ic = data.composite_inertia[k];
    f0(i) = -h(1);
    f1(i) = h(0);
    f2(i) = S(0);
    n0(i) = ic.xz;
    n1(i) = ic.yz;
    n2(i) = ic.zz;
    mass(i, i) = ic.zz;
    if (i == 0) break;
    const auto& r = rotations[k];
    const S c = r.c, s = r.s, ca = r.ca, sa = r.sa;
    const Vec3<S> p = joint_translation<S, S>(model.dh[k]);
    {
      // Every lane through joint i: rf = R f, n = R n + p x rf (R = RotX(alpha) RotZ(q), as rot does).
      const Lanes fx = c * f0 - s * f1;
      const Lanes fy = s * f0 + c * f1;
      const Lanes rf1 = ca * fy - sa * f2;
      const Lanes rf2 = sa * fy + ca * f2;
      const Lanes nx = c * n0 - s * n1;
      const Lanes ny = s * n0 + c * n1;
      const Lanes rn1 = ca * ny - sa * n2;
      const Lanes rn2 = sa * ny + ca * n2;
      n0 = nx + (p(1) * rf2 - p(2) * rf1);
      n1 = rn1 + (p(2) * fx - p(0) * rf2);
      n2 = rn2 + (p(0) * rf1 - p(1) * fx);
      f0 = fx;
      f1 = rf1;
      f2 = rf2;
      // Rows i..6 of column i - 1 (rows above are rewritten: the diagonal at the next joint, the
      // upper triangle by the mirror).
      mass.col(i - 1) = n2.template head<kJoints>().matrix();
    }
    // Composite of i into its parent: m' = m, h' = R h + m p,
    // I' = R I R' + 2 (Rh.p) 1 - p (Rh)' - Rh p' + m ((p.p) 1 - p p'), R I R' by the z then the x
    // rotation (each mixes two rows and two columns of the symmetric I).
    const S m = data.composite_mass[k];
    const Vec3<S> rh = rot(r, h);
    const S t00 = c * ic.xx - s * ic.xy, t01 = c * ic.xy - s * ic.yy;
    const S t10 = s * ic.xx + c * ic.xy, t11 = s * ic.xy + c * ic.yy;
    const S z00 = c * t00 - s * t01, z01 = s * t00 + c * t01, z11 = s * t10 + c * t11;
    const S z02 = c * ic.xz - s * ic.yz, z12 = s * ic.xz + c * ic.yz, z22 = ic.zz;
    const S u11 = ca * z11 - sa * z12, u12 = ca * z12 - sa * z22;
    const S u21 = sa * z11 + ca * z12, u22 = sa * z12 + ca * z22;
    const S diag = S(2) * (rh(0) * p(0) + rh(1) * p(1) + rh(2) * p(2)) + m * (p(0) * p(0) + p(1) * p(1) + p(2) * p(2));
    const auto shift = [&](int a, int b) { return -(p(a) * rh(b)) - rh(a) * p(b) - m * (p(a) * p(b)); };
    Sym3<S>& ip = data.composite_inertia[k - 1];
    ip.xx += z00 + (shift(0, 0) + diag);
    ip.xy += (ca * z01 - sa * z02) + shift(0, 1);
    ip.xz += (sa * z01 + ca * z02) + shift(0, 2);
    ip.yy += (ca * u11 - sa * u12) + (shift(1, 1) + diag);
    ip.yz += (sa * u11 + ca * u12) + shift(1, 2);
    ip.zz += (sa * u21 + ca * u22) + (shift(2, 2) + diag);
    data.composite_mass[k - 1] += m;
    data.composite_h[k - 1] += rh + m * p;
  }
  for (int j = 1; j < kJoints; ++j)
    for (int i = 0; i < j; ++i) mass(i, j) = mass(j, i);
  if (&mass != &data.mass_matrix) data.mass_matrix = mass;
}
}  // namespace detail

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
  using detail::cross;
  // Pass 1 (outward): velocities, bias accelerations c_i, bias forces pA_i, IA_i = body inertia.
  detail::joint_rotations(model, q, ws.rotation);
  Vec3<S> om = Vec3<S>::Zero();
  Vec3<S> vel = Vec3<S>::Zero();
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto& row = model.dh[k];
    const auto& r = ws.rotation[k];
    const Vec3<S> p = detail::joint_translation<S, S>(row);
    vel = detail::rot_t(r, Vec3<S>(vel + cross<S>(om, p)));
    om = detail::rot_t(r, om);
    om(2) += qd(i);
    // c = v x (z qd): angular w x z qd, linear v x z qd  (x z = (y, -x, 0)).
    Vec<S, 6>& c = ws.bias_acceleration[k];
    c(0) = om(1) * qd(i);
    c(1) = -om(0) * qd(i);
    c(2) = S(0);
    c(3) = vel(1) * qd(i);
    c(4) = -vel(0) * qd(i);
    c(5) = S(0);
    const BodyInertia<S>& b = model.body[k];
    // I v = [I_o w + h x v; m v - h x w];  pA = v x* (I v) = [w x n + v x f; w x f].
    const Vec3<S> n = detail::mul(b.inertia_origin, om) + cross<S>(b.h, vel);
    const Vec3<S> f = b.mass * vel - cross<S>(b.h, om);
    ws.bias_force[k].template head<3>() = cross<S>(om, n) + cross<S>(vel, f);
    ws.bias_force[k].template tail<3>() = cross<S>(om, f);
    // IA = [[I_o, [h]x], [[h]x', m 1]].
    const Mat3<S>& io = b.inertia_origin;
    ws.inertia_a[k] = detail::Sym3<S>{io(0, 0), io(1, 0), io(2, 0), io(1, 1), io(2, 1), io(2, 2)};
    ws.inertia_b[k] = detail::skew(b.h);
    ws.inertia_c[k] = detail::Sym3<S>{b.mass, S(0), S(0), b.mass, S(0), b.mass};
  }
  // Pass 2 (inward): articulated inertias and bias forces. The joint axis is z, so U = IA S is column 2
  // of IA and D = S' IA S its (2, 2) entry; Ia = IA - U U' / D then has a zero angular-z row and
  // column (Ia S = 0), which are dropped rather than computed as rounding residue. The transform to the
  // parent, X' Ia X with X' = [[R, P R], [0, R]] (P = [p]x, R = RotX(alpha) RotZ(q)), is done on the
  // blocks: the z rotation and the x rotation each mix two rows and two columns, and only the distinct
  // entries of the symmetric blocks are computed.
  for (int i = kJoints - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const detail::Sym3<S>& A = ws.inertia_a[k];
    const Mat3<S>& B = ws.inertia_b[k];
    const detail::Sym3<S>& C = ws.inertia_c[k];
    const Vec<S, 6>& pa = ws.bias_force[k];
    Vec<S, 6>& u = ws.u_vector[k];
    u(0) = A.xz;
    u(1) = A.yz;
    u(2) = A.zz;
    u(3) = B(2, 0);
    u(4) = B(2, 1);
    u(5) = B(2, 2);
    const S d_inv = S(1) / A.zz;
    const S us = tau(i) - pa(2);
    ws.d_inv[k] = d_inv;
    ws.u_scalar[k] = us;
    if (i == 0) break;
    const Vec<S, 6> w = d_inv * u;
    // Ia = IA - U U' / D without the angular-z row and column.
    const S axx = A.xx - u(0) * w(0), axy = A.xy - u(0) * w(1), ayy = A.yy - u(1) * w(1);
    Mat3<S> bm;  // rows 0, 1 of Ia's upper-right block (row 2 is zero)
    for (int col = 0; col < 3; ++col) {
      bm(0, col) = B(0, col) - u(0) * w(3 + col);
      bm(1, col) = B(1, col) - u(1) * w(3 + col);
      bm(2, col) = S(0);
    }
    const S cxx = C.xx - u(3) * w(3), cxy = C.xy - u(3) * w(4), cxz = C.xz - u(3) * w(5);
    const S cyy = C.yy - u(4) * w(4), cyz = C.yz - u(4) * w(5), czz = C.zz - u(5) * w(5);
    // pa' = pA + Ia c + U us / D  (c = (c0, c1, 0, c3, c4, 0)).
    const Vec<S, 6>& c = ws.bias_acceleration[k];
    const S s = us * d_inv;
    Vec3<S> pn, pf;
    pn(0) = pa(0) + axx * c(0) + axy * c(1) + bm(0, 0) * c(3) + bm(0, 1) * c(4) + u(0) * s;
    pn(1) = pa(1) + axy * c(0) + ayy * c(1) + bm(1, 0) * c(3) + bm(1, 1) * c(4) + u(1) * s;
    pn(2) = pa(2) + u(2) * s;
    pf(0) = pa(3) + bm(0, 0) * c(0) + bm(1, 0) * c(1) + cxx * c(3) + cxy * c(4) + u(3) * s;
    pf(1) = pa(4) + bm(0, 1) * c(0) + bm(1, 1) * c(1) + cxy * c(3) + cyy * c(4) + u(4) * s;
    pf(2) = pa(5) + bm(0, 2) * c(0) + bm(1, 2) * c(1) + cxz * c(3) + cyz * c(4) + u(5) * s;
    const auto& r = ws.rotation[k];
    const S cq = r.c, sq = r.s, ca = r.ca, sa = r.sa;
    // z rotation: M -> Rz M Rz'.
    // A (xy block only).
    const S ta00 = cq * axx - sq * axy, ta01 = cq * axy - sq * ayy;
    const S ta10 = sq * axx + cq * axy, ta11 = sq * axy + cq * ayy;
    const S za00 = cq * ta00 - sq * ta01, za01 = sq * ta00 + cq * ta01, za11 = sq * ta10 + cq * ta11;
    // B (row 2 zero).
    Mat3<S> zb;
    for (int col = 0; col < 3; ++col) {
      const S t0 = cq * bm(0, col) - sq * bm(1, col);
      const S t1 = sq * bm(0, col) + cq * bm(1, col);
      zb(0, col) = t0;
      zb(1, col) = t1;
    }
    for (int rr = 0; rr < 2; ++rr) {
      const S t0 = zb(rr, 0), t1 = zb(rr, 1);
      zb(rr, 0) = cq * t0 - sq * t1;
      zb(rr, 1) = sq * t0 + cq * t1;
    }
    // C (full symmetric).
    const S tc00 = cq * cxx - sq * cxy, tc01 = cq * cxy - sq * cyy;
    const S tc10 = sq * cxx + cq * cxy, tc11 = sq * cxy + cq * cyy;
    const S zc00 = cq * tc00 - sq * tc01, zc01 = sq * tc00 + cq * tc01, zc11 = sq * tc10 + cq * tc11;
    const S zc02 = cq * cxz - sq * cyz, zc12 = sq * cxz + cq * cyz, zc22 = czz;
    // x rotation: rows and columns 1, 2 mixed (Rx = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]).
    // A: its z row and column are zero.
    detail::Sym3<S> a1{za00, ca * za01, sa * za01, ca * (ca * za11), sa * (ca * za11), sa * (sa * za11)};
    // B: row 2 is zero before the left mix.
    Mat3<S> b1;
    for (int col = 0; col < 3; ++col) {
      b1(0, col) = zb(0, col);
      b1(1, col) = ca * zb(1, col);
      b1(2, col) = sa * zb(1, col);
    }
    for (int rr = 0; rr < 3; ++rr) {
      const S t1 = b1(rr, 1), t2 = b1(rr, 2);
      b1(rr, 1) = ca * t1 - sa * t2;
      b1(rr, 2) = sa * t1 + ca * t2;
    }
    // C.
    const S t01 = zc01, t02 = zc02;
    const S t11 = ca * zc11 - sa * zc12, t12 = ca * zc12 - sa * zc22;
    const S t21 = sa * zc11 + ca * zc12, t22 = sa * zc12 + ca * zc22;
    Mat3<S> c1;  // full (both triangles) for the translation products
    c1(0, 0) = zc00;
    c1(0, 1) = c1(1, 0) = ca * t01 - sa * t02;
    c1(0, 2) = c1(2, 0) = sa * t01 + ca * t02;
    c1(1, 1) = ca * t11 - sa * t12;
    c1(1, 2) = c1(2, 1) = sa * t11 + ca * t12;
    c1(2, 2) = sa * t21 + ca * t22;
    // Translation: b2 = b1 + P c1, a2 = a1 + X + X' + Y P' with X = P b1', Y = P c1.
    const Vec3<S> p = detail::joint_translation<S, S>(model.dh[k]);
    Mat3<S> y, x;
    for (int col = 0; col < 3; ++col) {
      y.col(col) = cross<S>(p, Vec3<S>(c1.col(col)));
      x.col(col) = cross<S>(p, Vec3<S>(b1.row(col).transpose()));
    }
    Mat3<S> z;  // Y P' = (P Y')': z(j, rr) = (p x row rr of Y)_j
    for (int rr = 0; rr < 3; ++rr) z.col(rr) = cross<S>(p, Vec3<S>(y.row(rr).transpose()));
    detail::Sym3<S>& ap = ws.inertia_a[k - 1];
    ap.xx += a1.xx + (x(0, 0) + x(0, 0)) + z(0, 0);
    ap.xy += a1.xy + (x(1, 0) + x(0, 1)) + z(1, 0);
    ap.xz += a1.xz + (x(2, 0) + x(0, 2)) + z(2, 0);
    ap.yy += a1.yy + (x(1, 1) + x(1, 1)) + z(1, 1);
    ap.yz += a1.yz + (x(2, 1) + x(1, 2)) + z(2, 1);
    ap.zz += a1.zz + (x(2, 2) + x(2, 2)) + z(2, 2);
    ws.inertia_b[k - 1] += b1 + y;
    detail::Sym3<S>& cp = ws.inertia_c[k - 1];
    cp.xx += c1(0, 0);
    cp.xy += c1(1, 0);
    cp.xz += c1(2, 0);
    cp.yy += c1(1, 1);
    cp.yz += c1(2, 1);
    cp.zz += c1(2, 2);
    const Vec3<S> rf = detail::rot(r, pf);
    const Vec3<S> rn = detail::rot(r, pn);
    ws.bias_force[k - 1].template head<3>() += rn + cross<S>(p, rf);
    ws.bias_force[k - 1].template tail<3>() += rf;
  }
  // Pass 3 (outward): accelerations. Base spatial acceleration [0; -g].
  Vec3<S> alpha = Vec3<S>::Zero();
  Vec3<S> acc = -model.gravity;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto& r = ws.rotation[k];
    const Vec3<S> p = detail::joint_translation<S, S>(model.dh[k]);
    acc = detail::rot_t(r, Vec3<S>(acc + cross<S>(alpha, p)));
    alpha = detail::rot_t(r, alpha);
    const Vec<S, 6>& c = ws.bias_acceleration[k];
    alpha(0) += c(0);
    alpha(1) += c(1);
    acc(0) += c(3);
    acc(1) += c(4);
    const Vec<S, 6>& u = ws.u_vector[k];
    const S ua = u(0) * alpha(0) + u(1) * alpha(1) + u(2) * alpha(2) + u(3) * acc(0) + u(4) * acc(1) + u(5) * acc(2);
    const S qddi = (ws.u_scalar[k] - ua) * ws.d_inv[k];
    qdd(i) = qddi;
    alpha(2) += qddi;
  }
  return ModelStatus::ok;
}

// aba, then the forward kinematics at the same q from the same joint rotations (the trigonometric
// functions of q evaluated once): qdd as aba gives it, data's frames as forward_kinematics leaves them.
// Failure: non-finite q, qd or tau -> non_finite_input, qdd = 0, every frame reset to the identity.
template <typename S>
inline ModelStatus aba_with_kinematics(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                       const In<JointVec<S>>& qd, const In<JointVec<S>>& tau, JointVec<S>& qdd) noexcept {
  const ModelStatus st = aba(model, data, q, qd, tau, qdd);
  if (st != ModelStatus::ok) {
    detail::reset_frames(data);
    return st;
  }
  detail::forward_kinematics_kernel(model, data, [&](std::size_t k) { return data.aba.rotation[k]; });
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
