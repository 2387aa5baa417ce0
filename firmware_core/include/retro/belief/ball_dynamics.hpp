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
// Exploits J = alpha I + beta v v^T (alpha = -k|v|, beta = -k/|v|), so B = b0 I + b1 v v^T and
// C = c0 I + c1 v v^T, and every product with them is a scaled copy plus a rank-1 term:
//   M     = Ppv + B Pvv                  = Ppv + b0 Pvv + b1 v w^T,          w = Pvv v
//   Ppp'  = Ppp + M B + B Ppv^T          = Ppp + b0 (M + Ppv^T) + b1 (M v v^T + v (Ppv v)^T)
//   Ppv'  = M C                          = c0 M + c1 (M v) v^T
//   Pvv'  = C Pvv C                      = c0^2 Pvv + c0 c1 (w v^T + v w^T) + c1^2 (v^T w) v v^T
// The result is exactly symmetric (upper triangles computed as averages of both orderings, mirrored).
// propagate_covariance_at takes |v|^2 = s2 and |v| = s precomputed (propagate_step shares them with
// RK4's second stage); propagate_covariance computes them.
template <typename Scalar>
inline void propagate_covariance_at(Scalar k, const Vec3<Scalar>& v, Scalar s2, Scalar s, Scalar h, Scalar q_m2_s3,
                                    BallCovariance<Scalar>& P) noexcept {
  Scalar alpha = Scalar(0), beta = Scalar(0);
  if (s > Scalar(1e-9)) {
    alpha = -k * s;
    beta = -k / s;
  }
  const Scalar hh2 = Scalar(0.5) * h * h;
  const Scalar b0 = h + hh2 * alpha, b1 = hh2 * beta;
  const Scalar c0 = Scalar(1) + h * alpha + hh2 * alpha * alpha;
  const Scalar c1 = h * beta + hh2 * (Scalar(2) * alpha * beta + beta * beta * s2);

  // Blocks of P (P symmetric: only the upper triangles of Ppp and Pvv are read).
  const Mat3<Scalar> Ppv = P.template topRightCorner<3, 3>();
  Vec3<Scalar> w;  // Pvv v
  for (int i = 0; i < 3; ++i) w(i) = P(3 + i, 3) * v(0) + P(3 + i, 4) * v(1) + P(3 + i, 5) * v(2);
  Mat3<Scalar> M;  // Ppv + b0 Pvv + b1 v w^T
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) M(i, j) = Ppv(i, j) + b0 * P(3 + i, 3 + j) + b1 * v(i) * w(j);
  const Vec3<Scalar> Mv = M * v;
  const Vec3<Scalar> Ppv_v = Ppv * v;
  const Scalar vw = v.dot(w);
  const Scalar cc = c0 * c1, c00 = c0 * c0, c11 = c1 * c1 * vw;
  Scalar qpp = Scalar(0), qpv = Scalar(0), qvv = Scalar(0);
  if (h > Scalar(0) && q_m2_s3 > Scalar(0)) {
    qpp = q_m2_s3 * h * h * h / Scalar(3);
    qpv = q_m2_s3 * hh2;
    qvv = q_m2_s3 * h;
  }
  // Ppv' = c0 M + c1 (M v) v^T (full block; written to both off-diagonal blocks).
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const Scalar val = c0 * M(i, j) + c1 * Mv(i) * v(j) + (i == j ? qpv : Scalar(0));
      P(i, 3 + j) = val;
      P(3 + j, i) = val;
    }
  // Symmetric blocks: compute the upper triangle as the average of (i,j) and (j,i) of the formulas, mirror.
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i <= j; ++i) {
      const Scalar pp_ij = b0 * (M(i, j) + Ppv(j, i)) + b1 * (Mv(i) * v(j) + v(i) * Ppv_v(j));
      const Scalar pp_ji = b0 * (M(j, i) + Ppv(i, j)) + b1 * (Mv(j) * v(i) + v(j) * Ppv_v(i));
      const Scalar pp = P(i, j) + Scalar(0.5) * (pp_ij + pp_ji) + (i == j ? qpp : Scalar(0));
      const Scalar vv = c00 * P(3 + i, 3 + j) + cc * (w(i) * v(j) + v(i) * w(j)) + c11 * v(i) * v(j) +
                        (i == j ? qvv : Scalar(0));
      P(i, j) = pp;
      P(j, i) = pp;
      P(3 + i, 3 + j) = vv;
      P(3 + j, 3 + i) = vv;
    }
}

template <typename Scalar>
inline void propagate_covariance(Scalar k, const Vec3<Scalar>& v, Scalar h, Scalar q_m2_s3,
                                 BallCovariance<Scalar>& P) noexcept {
  using std::sqrt;
  const Scalar s2 = v.squaredNorm();
  propagate_covariance_at(k, v, s2, sqrt(s2), h, q_m2_s3, P);
}

// Mean and covariance over one step h: the covariance uses J at the RK4 mid-step velocity
// v + h/2 a(v) (RK4's second stage), evaluated before the mean moves. The second stage's velocity and
// speed are computed once and shared (the same bits as propagate_covariance followed by rk4_step).
template <typename Scalar>
inline void propagate_step(const Vec3<Scalar>& g, Scalar k, Scalar h, Scalar q_m2_s3, Vec3<Scalar>& p,
                           Vec3<Scalar>& v, BallCovariance<Scalar>& P) noexcept {
  using std::sqrt;
  const Scalar half = Scalar(0.5) * h;
  const Vec3<Scalar> a1 = ball_acceleration(g, k, v);
  const Vec3<Scalar> v2 = v + half * a1;
  const Scalar n2 = v2.squaredNorm();
  const Scalar s2 = sqrt(n2);
  propagate_covariance_at(k, v2, n2, s2, h, q_m2_s3, P);
  const Vec3<Scalar> a2 = g - (k * s2) * v2;
  const Vec3<Scalar> v3 = v + half * a2;
  const Vec3<Scalar> a3 = ball_acceleration(g, k, v3);
  const Vec3<Scalar> v4 = v + h * a3;
  const Vec3<Scalar> a4 = ball_acceleration(g, k, v4);
  const Scalar sixth = h / Scalar(6);
  p += sixth * (v + Scalar(2) * v2 + Scalar(2) * v3 + v4);
  v += sixth * (a1 + Scalar(2) * a2 + Scalar(2) * a3 + a4);
}

}  // namespace retro::belief
