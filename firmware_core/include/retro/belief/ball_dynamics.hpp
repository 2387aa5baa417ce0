#pragma once
// Ballistic flight with gravity and quadratic air drag, and its linearisation.
//
//   p' = v,   v' = g - k |v| v,   k = rho * Cd * pi r^2 / (2 m)   (1/m)
//
// The state is x = (p, v) in R^6 (m, m/s). The mean is propagated with classical RK4; the covariance
// with the state-transition matrix of the linearised dynamics A = [0 I; 0 J], J = dv'/dv =
// -k (|v| I + v v^T / |v|) (symmetric), evaluated at the mid-step velocity and expanded to second
// order: Phi = [I, h I + h^2/2 J; 0, I + h J + h^2/2 J^2]. For a tennis ball (k = 0.018 1/m) at 20 m/s,
// h |J| < 0.008 for h = 10 ms, so the neglected third-order terms are below 1e-7 relative.
// Process noise: white acceleration noise of spectral density q (m^2/s^3) on each axis,
//   Q = q [h^3/3 I, h^2/2 I; h^2/2 I, h I].
// All functions are allocation-free, branch-bounded and deterministic.
#include <cmath>

#include "retro/core/fixed_types.hpp"

namespace retro::belief {

template <typename Scalar>
using BallState = Vec<Scalar, 6>;  // (p m, v m/s)
template <typename Scalar>
using BallCovariance = Mat<Scalar, 6, 6>;

// Physical parameters of the ball (tennis ball defaults) and of the world.
template <typename Scalar>
struct BallParams {
  Scalar mass_kg = Scalar(0.057);
  Scalar radius_m = Scalar(0.033);
  Scalar drag_coefficient = Scalar(0.5);
  Scalar air_density_kg_m3 = Scalar(1.2);
  Vec3<Scalar> gravity_m_s2 = Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(-9.81));

  // k = rho Cd A / (2 m), 1/m. Zero for non-positive mass (no drag rather than a division by zero).
  [[nodiscard]] Scalar drag_k() const noexcept {
    if (!(mass_kg > Scalar(0))) return Scalar(0);
    const Scalar area = Scalar(3.14159265358979323846) * radius_m * radius_m;
    return air_density_kg_m3 * drag_coefficient * area / (Scalar(2) * mass_kg);
  }
};

// Acceleration g - k |v| v (m/s^2).
template <typename Scalar>
[[nodiscard]] inline Vec3<Scalar> ball_acceleration(const Vec3<Scalar>& g, Scalar k, const Vec3<Scalar>& v) noexcept {
  using std::sqrt;
  const Scalar speed = sqrt(v.squaredNorm());
  return g - (k * speed) * v;
}

// J = d(acceleration)/dv = -k (|v| I + v v^T / |v|); zero at rest (the limit |v| -> 0).
template <typename Scalar>
[[nodiscard]] inline Mat3<Scalar> drag_jacobian(Scalar k, const Vec3<Scalar>& v) noexcept {
  using std::sqrt;
  const Scalar speed = sqrt(v.squaredNorm());
  Mat3<Scalar> J = Mat3<Scalar>::Zero();
  if (speed > Scalar(1e-9)) {
    J.noalias() = (-k / speed) * (v * v.transpose());
    J.diagonal().array() -= k * speed;
  }
  return J;
}

// One RK4 step of the mean, of length h (s, may be negative for backward propagation).
template <typename Scalar>
inline void rk4_step(const Vec3<Scalar>& g, Scalar k, Scalar h, Vec3<Scalar>& p, Vec3<Scalar>& v) noexcept {
  const Scalar half = Scalar(0.5) * h;
  const Vec3<Scalar> a1 = ball_acceleration(g, k, v);
  const Vec3<Scalar> v2 = v + half * a1;
  const Vec3<Scalar> a2 = ball_acceleration(g, k, v2);
  const Vec3<Scalar> v3 = v + half * a2;
  const Vec3<Scalar> a3 = ball_acceleration(g, k, v3);
  const Vec3<Scalar> v4 = v + h * a3;
  const Vec3<Scalar> a4 = ball_acceleration(g, k, v4);
  const Scalar sixth = h / Scalar(6);
  p += sixth * (v + Scalar(2) * v2 + Scalar(2) * v3 + v4);
  v += sixth * (a1 + Scalar(2) * a2 + Scalar(2) * a3 + a4);
}

// Covariance propagation over one step h with the block state-transition matrix described above,
// J evaluated at the velocity v_mid. q_m2_s3 >= 0 is the white-acceleration spectral density; it is
// applied only for h > 0 (backward propagation transports the covariance without adding noise).
// Works on the 3x3 blocks (Ppp, Ppv, Pvv) and keeps the result exactly symmetric.
template <typename Scalar>
inline void propagate_covariance(Scalar k, const Vec3<Scalar>& v_mid, Scalar h, Scalar q_m2_s3,
                                 BallCovariance<Scalar>& P) noexcept {
  const Mat3<Scalar> J = drag_jacobian(k, v_mid);
  Mat3<Scalar> J2;
  J2.noalias() = J.lazyProduct(J);
  const Scalar hh2 = Scalar(0.5) * h * h;
  Mat3<Scalar> B = hh2 * J;  // h I + h^2/2 J
  B.diagonal().array() += h;
  Mat3<Scalar> C = h * J + hh2 * J2;  // I + h J + h^2/2 J^2
  C.diagonal().array() += Scalar(1);

  const Mat3<Scalar> Ppp = P.template topLeftCorner<3, 3>();
  const Mat3<Scalar> Ppv = P.template topRightCorner<3, 3>();
  const Mat3<Scalar> Pvv = P.template bottomRightCorner<3, 3>();
  Mat3<Scalar> M = Ppv;  // Ppv + B Pvv
  M.noalias() += B.lazyProduct(Pvv);
  Mat3<Scalar> new_pp = Ppp;  // Ppp + M B + B Ppv^T
  new_pp.noalias() += M.lazyProduct(B);
  new_pp.noalias() += B.lazyProduct(Ppv.transpose());
  Mat3<Scalar> new_pv;
  new_pv.noalias() = M.lazyProduct(C);
  Mat3<Scalar> CPvv;
  CPvv.noalias() = C.lazyProduct(Pvv);
  Mat3<Scalar> new_vv;
  new_vv.noalias() = CPvv.lazyProduct(C);
  if (h > Scalar(0) && q_m2_s3 > Scalar(0)) {
    const Scalar qpp = q_m2_s3 * h * h * h / Scalar(3);
    const Scalar qpv = q_m2_s3 * hh2;
    const Scalar qvv = q_m2_s3 * h;
    new_pp.diagonal().array() += qpp;
    new_pv.diagonal().array() += qpv;
    new_vv.diagonal().array() += qvv;
  }
  // Exact symmetry (the products above are symmetric only up to rounding).
  P.template topLeftCorner<3, 3>() = Scalar(0.5) * (new_pp + new_pp.transpose());
  P.template bottomRightCorner<3, 3>() = Scalar(0.5) * (new_vv + new_vv.transpose());
  P.template topRightCorner<3, 3>() = new_pv;
  P.template bottomLeftCorner<3, 3>() = new_pv.transpose();
}

// Mean and covariance over one step h: the covariance uses J at the RK4 mid-step velocity estimate.
template <typename Scalar>
inline void propagate_step(const Vec3<Scalar>& g, Scalar k, Scalar h, Scalar q_m2_s3, Vec3<Scalar>& p,
                           Vec3<Scalar>& v, BallCovariance<Scalar>& P) noexcept {
  const Vec3<Scalar> v_mid = v + (Scalar(0.5) * h) * ball_acceleration(g, k, v);
  propagate_covariance(k, v_mid, h, q_m2_s3, P);
  rk4_step(g, k, h, p, v);
}

}  // namespace retro::belief
