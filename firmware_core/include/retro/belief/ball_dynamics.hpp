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
#include <type_traits>

#include "retro/core/finite.hpp"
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
template <typename Scalar>
inline void propagate_covariance(Scalar k, const Vec3<Scalar>& v, Scalar h, Scalar q_m2_s3,
                                 BallCovariance<Scalar>& P) noexcept {
  using std::sqrt;
  const Scalar s2 = v.squaredNorm();
  const Scalar s = sqrt(s2);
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

// Mean and covariance over one step h: the covariance uses J at the RK4 mid-step velocity
// v + h/2 a(v) (RK4's second stage), evaluated before the mean moves. (Sharing that stage with rk4_step
// by hand saved nothing: GCC already merges the duplicate, docs/belief.md.)
template <typename Scalar>
inline void propagate_step(const Vec3<Scalar>& g, Scalar k, Scalar h, Scalar q_m2_s3, Vec3<Scalar>& p,
                           Vec3<Scalar>& v, BallCovariance<Scalar>& P) noexcept {
  const Vec3<Scalar> v_mid = v + (Scalar(0.5) * h) * ball_acceleration(g, k, v);
  propagate_covariance(k, v_mid, h, q_m2_s3, P);
  rk4_step(g, k, h, p, v);
}


// ---------------------------------------------------------------------------------------------------
// Horizon kernels (used by predict_belief, belief_trajectory.hpp). The tracker keeps the RK4 functions
// above; the horizon, which runs T (100) steps per call, uses cheaper kernels of comparable accuracy:
//
// Mean: a midpoint step with its local error terms up to h^4 added analytically ("corrected midpoint"),
//   a1 = f(v), vm = v + h/2 a1, am = f(vm),
//   v += h am + h^3/6 J^2 a1 + h^3/24 f''(a1, a1) + h^4 e4,
//   p += h v + h^2/6 (a1 + 2 am) + h^4/24 J^2 a1 + h^5 e5,
//   e4 = f'''/48 + f''(J a1, a1)/8 + J (f''(a1, a1) + J^2 a1)/24,
//   e5 = f'''/720 + f''(J a1, a1)/40 + J (f''(a1, a1) + J^2 a1)/120,
// with f(v) = g - k|v| v and its derivatives at the step start (s = |v|, s' = v.a/s, m = (|a|^2 - s'^2)/s):
//   J a = -k (s a + s' v),  f''(v)[a, b] = -k ((v.a/s) b + (v.b/s) a + ((a.b) - (v.a)(v.b)/s^2)/s v),
//   f'''(v)[a, a, a] = -3 k m (a - (s'/s) v).
// These are the differences between the exact Taylor series of the flow (v'''' = f''' + 3 f''(J f, f)
// + J f''(f, f) + J^3 f) and that of the midpoint step, so the method is fourth order, with two square
// roots and one division per step against RK4's four square roots. Measured against the adaptive
// reference integrator in docs/belief.md (Cost).
//
// Covariance: the blocks of P in padded 3x3 form (columns are kHorizonLanes long: one SIMD packet when
// Eigen vectorises, plain 3-vectors otherwise; both layouts give the same bits), with Ppv and
// Pvp = Ppv^T both kept so every update is a column operation. One step of length dt with J frozen at
// the step's midpoint velocity v (J = alpha I + beta v v^T, alpha = -k|v|, beta = -k/|v|):
//   P <- F P F^T + Qd, F = [I B; 0 C], B = b0 I + b1 v v^T, C = c0 I + c1 v v^T, computed as in
//   propagate_covariance (scaled copies plus rank-1 terms), with B and C to third order in dt J and the
//   white-acceleration noise integral Qd to second order in J (covariance_block_step). The tracker's
//   propagate_covariance stops at second order and uses the J-free Qd; over the horizon's longer steps
//   the J terms of Qd matter (docs/belief.md, Cost).

#if defined(EIGEN_VECTORIZE)
inline constexpr int kHorizonLanes = 4;  // a padded 3-vector is one packet (AVX: 4 doubles, SSE: 4 floats)
#else
inline constexpr int kHorizonLanes = 3;
#endif

template <typename Scalar, int L = kHorizonLanes>
using LaneVec = Vec<Scalar, L>;  // (x, y, z[, 0]): lanes beyond 3 are zero

template <typename Scalar, int L = kHorizonLanes>
struct BallCovarianceBlocks {
  static_assert(L == 3 || L == 4, "a padded 3-vector has 3 or 4 lanes");
  Mat<Scalar, L, 3> pp = Mat<Scalar, L, 3>::Zero();  // Cov(p, p)
  Mat<Scalar, L, 3> pv = Mat<Scalar, L, 3>::Zero();  // Cov(p, v)
  Mat<Scalar, L, 3> vp = Mat<Scalar, L, 3>::Zero();  // Cov(v, p) = pv^T, bit for bit
  Mat<Scalar, L, 3> vv = Mat<Scalar, L, 3>::Zero();  // Cov(v, v)
};

// Blocks from a 6x6 covariance (symmetrised by reading its upper triangle).
template <typename Scalar, int L>
inline void load_covariance_blocks(const BallCovariance<Scalar>& P, BallCovarianceBlocks<Scalar, L>& c) noexcept {
  c = BallCovarianceBlocks<Scalar, L>{};
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const int lo = i < j ? i : j, hi = i < j ? j : i;
      c.pp(i, j) = P(lo, hi);
      c.vv(i, j) = P(3 + lo, 3 + hi);
      c.pv(i, j) = P(i, 3 + j);
      c.vp(i, j) = P(j, 3 + i);
    }
}

template <typename Scalar, int L>
[[nodiscard]] inline bool blocks_finite(const BallCovarianceBlocks<Scalar, L>& c) noexcept {
  return all_finite(c.pp) && all_finite(c.pv) && all_finite(c.vp) && all_finite(c.vv);
}

template <typename Scalar, int L>
[[nodiscard]] inline Scalar dot3(const LaneVec<Scalar, L>& a, const LaneVec<Scalar, L>& b) noexcept {
  const LaneVec<Scalar, L> m = a.cwiseProduct(b);  // one packet product when vectorised
  return m(0) + m(1) + m(2);                        // fixed order: the same bits for 3 and 4 lanes
}

// Per-horizon constants of the corrected-midpoint step of length h.
template <typename Scalar>
struct MidpointStepConstants {
  Scalar h = Scalar(0), half_h = Scalar(0), h2_6 = Scalar(0), h3_6 = Scalar(0), h3_24 = Scalar(0), h4_24 = Scalar(0);
  Scalar h4 = Scalar(0), h5 = Scalar(0);
  explicit MidpointStepConstants(Scalar h_s) noexcept
      : h(h_s), half_h(Scalar(0.5) * h_s), h2_6(h_s * h_s / Scalar(6)), h3_6(h_s * h_s * h_s / Scalar(6)),
        h3_24(h_s * h_s * h_s / Scalar(24)), h4_24(h_s * h_s * h_s * h_s / Scalar(24)), h4(h_s * h_s * h_s * h_s),
        h5(h_s * h_s * h_s * h_s * h_s) {}
};

// What one mean step leaves for the covariance: the speed at the step start and its inverse (0 below
// 1e-9 m/s, where drag and its Jacobian vanish), and the midpoint velocity and speed.
template <typename Scalar, int L>
struct MidpointStage {
  Scalar speed = Scalar(0), inv_speed = Scalar(0);      // |v|, 1/|v| at the step start
  LaneVec<Scalar, L> v_mid = LaneVec<Scalar, L>::Zero();  // v + h/2 f(v)
  Scalar speed_mid = Scalar(0);                           // |v_mid|
};

// One corrected-midpoint step (see above) of (p, v) by c.h > 0.
template <typename Scalar, int L>
inline void corrected_midpoint_step(const LaneVec<Scalar, L>& g, Scalar k, const MidpointStepConstants<Scalar>& c,
                                    LaneVec<Scalar, L>& p, LaneVec<Scalar, L>& v,
                                    MidpointStage<Scalar, L>& st) noexcept {
  using std::sqrt;
  using V = LaneVec<Scalar, L>;
  const Scalar s1 = sqrt(dot3<Scalar, L>(v, v));
  const V a1 = g - (k * s1) * v;
  st.speed = s1;
  st.v_mid = v + c.half_h * a1;
  st.speed_mid = sqrt(dot3<Scalar, L>(st.v_mid, st.v_mid));
  const V am = g - (k * st.speed_mid) * st.v_mid;
  V jja = V::Zero(), f2 = V::Zero(), e4 = V::Zero(), e5 = V::Zero();  // zero at rest
  st.inv_speed = Scalar(0);
  if (s1 > Scalar(1e-9)) {
    const Scalar r1 = Scalar(1) / s1;
    st.inv_speed = r1;
    const Scalar sdot = r1 * dot3<Scalar, L>(v, a1);  // d|v|/dt
    const V ja = (-k) * (s1 * a1 + sdot * v);          // J a1 = v''
    const Scalar rvja = r1 * dot3<Scalar, L>(v, ja);
    jja = (-k) * (s1 * ja + rvja * v);  // J^2 a1
    const Scalar mq = r1 * (dot3<Scalar, L>(a1, a1) - sdot * sdot);
    f2 = (-k) * ((Scalar(2) * sdot) * a1 + mq * v);                // f''(a1, a1)
    const V f3 = (Scalar(-3) * k * mq) * (a1 - (r1 * sdot) * v);  // f'''(a1, a1, a1)
    const V fja = (-k) * (rvja * a1 + sdot * ja + (r1 * (dot3<Scalar, L>(ja, a1) - rvja * sdot)) * v);  // f''(J a1, a1)
    const V x = f2 + jja;
    const V jx = (-k) * (s1 * x + (r1 * dot3<Scalar, L>(v, x)) * v);  // J f''(a1, a1) + J^3 a1
    e4 = (Scalar(1) / Scalar(48)) * f3 + Scalar(0.125) * fja + (Scalar(1) / Scalar(24)) * jx;
    e5 = (Scalar(1) / Scalar(720)) * f3 + Scalar(0.025) * fja + (Scalar(1) / Scalar(120)) * jx;
  }
  p += c.h * v + c.h2_6 * (a1 + Scalar(2) * am) + c.h4_24 * jja + c.h5 * e5;
  v += c.h * am + c.h3_6 * jja + c.h3_24 * f2 + c.h4 * e4;
}

// Per-horizon constants of a covariance step of length dt > 0 with noise density q >= 0: the powers of
// dt for the transition matrix and the noise integral's coefficients (see covariance_block_step).
template <typename Scalar>
struct CovarianceStepConstants {
  Scalar d1 = Scalar(0), d2 = Scalar(0), d3 = Scalar(0);  // dt, dt^2/2, dt^3/6
  Scalar qvv0 = Scalar(0), qvv1 = Scalar(0), qvv2 = Scalar(0);  // q (dt, dt^2, 2/3 dt^3)
  Scalar qpv0 = Scalar(0), qpv1 = Scalar(0), qpv2 = Scalar(0);  // q (dt^2/2, dt^3/2, 7/24 dt^4)
  Scalar qpp0 = Scalar(0), qpp1 = Scalar(0), qpp2 = Scalar(0);  // q (dt^3/3, dt^4/4, 7/60 dt^5)
  CovarianceStepConstants(Scalar dt_s, Scalar q_m2_s3) noexcept {
    const Scalar q = q_m2_s3 > Scalar(0) ? q_m2_s3 : Scalar(0);
    const Scalar t2 = dt_s * dt_s, t3 = t2 * dt_s, t4 = t3 * dt_s, t5 = t4 * dt_s;
    d1 = dt_s;
    d2 = Scalar(0.5) * t2;
    d3 = t3 / Scalar(6);
    qvv0 = q * dt_s;
    qvv1 = q * t2;
    qvv2 = q * (Scalar(2) * t3 / Scalar(3));
    qpv0 = q * (Scalar(0.5) * t2);
    qpv1 = q * (Scalar(0.5) * t3);
    qpv2 = q * (Scalar(7) * t4 / Scalar(24));
    qpp0 = q * (t3 / Scalar(3));
    qpp1 = q * (Scalar(0.25) * t4);
    qpp2 = q * (Scalar(7) * t5 / Scalar(60));
  }
};

// One covariance step (see above, constants for its length in `cs`) with J at the velocity v (speed |v|
// and its inverse given, inverse 0 for "at rest"). Powers of J stay in the algebra {I, v v^T}:
// J^2 = alpha^2 I + g2 v v^T, J^3 = alpha^3 I + g3 v v^T, so the third-order transition matrix
//   B = dt I + dt^2/2 J + dt^3/6 J^2,  C = I + dt J + dt^2/2 J^2 + dt^3/6 J^3
// and the second-order noise integral (Phi(tau) = [I, int e^{J s} ds; 0, e^{J tau}], J constant)
//   Qvv = q (dt I + dt^2 J + 2/3 dt^3 J^2),  Qpv = q (dt^2/2 I + dt^3/2 J + 7/24 dt^4 J^2),
//   Qpp = q (dt^3/3 I + dt^4/4 J + 7/60 dt^5 J^2)
// are all "scalar I + scalar v v^T" and cost a few scalar operations. Exactly symmetric: pp and vv come
// out symmetric and vp equal to pv^T, bit for bit (every entry is the mirror formula with its operands
// commuted).
template <typename Scalar, int L>
inline void covariance_block_step(Scalar k, const LaneVec<Scalar, L>& v, Scalar speed, Scalar inv_speed,
                                  const CovarianceStepConstants<Scalar>& cs, BallCovarianceBlocks<Scalar, L>& c) noexcept {
  using V = LaneVec<Scalar, L>;
  const Scalar alpha = -k * speed, beta = -k * inv_speed;
  const Scalar aa = alpha * alpha;
  const Scalar g2 = Scalar(2) * alpha * beta + beta * beta * (speed * speed);  // J^2 = aa I + g2 v v^T
  const Scalar g3 = alpha * g2 + aa * beta + beta * g2 * (speed * speed);      // J^3 = aa alpha I + g3 v v^T
  const Scalar b0 = cs.d1 + cs.d2 * alpha + cs.d3 * aa, b1 = cs.d2 * beta + cs.d3 * g2;
  const Scalar c0 = Scalar(1) + cs.d1 * alpha + cs.d2 * aa + cs.d3 * (aa * alpha);
  const Scalar c1 = cs.d1 * beta + cs.d2 * g2 + cs.d3 * g3;
  const Scalar qvv_i = cs.qvv0 + cs.qvv1 * alpha + cs.qvv2 * aa, qvv_r = cs.qvv1 * beta + cs.qvv2 * g2;
  const Scalar qpv_i = cs.qpv0 + cs.qpv1 * alpha + cs.qpv2 * aa, qpv_r = cs.qpv1 * beta + cs.qpv2 * g2;
  const Scalar qpp_i = cs.qpp0 + cs.qpp1 * alpha + cs.qpp2 * aa, qpp_r = cs.qpp1 * beta + cs.qpp2 * g2;

  const Scalar v0 = v(0), v1 = v(1), v2 = v(2);
  const V w = c.vv.col(0) * v0 + c.vv.col(1) * v1 + c.vv.col(2) * v2;  // Pvv v
  const V u = c.pv.col(0) * v0 + c.pv.col(1) * v1 + c.pv.col(2) * v2;  // Ppv v
  const Scalar vw = dot3<Scalar, L>(v, w);
  const V t = u + b0 * w;                                        // M v without its rank-1 part, M = Ppv + B Pvv
  const V hm = c1 * t + (c1 * (b1 * vw) + qpv_r) * v;            // c1 M v (+ the rank-1 part of Qpv)
  const V y = b1 * t + (b1 * (Scalar(0.5) * b1 * vw) + Scalar(0.5) * qpp_r) * v;
  const V z = (c0 * c1) * w + (Scalar(0.5) * c1 * c1 * vw + Scalar(0.5) * qvv_r) * v;
  const V gv = (c0 * b1) * v;
  const Scalar b00 = b0 * b0, c00 = c0 * c0, c0b0 = c0 * b0;
  // Column j of each block, in place (column j of the new blocks reads only column j of the old ones and
  // the vectors above), written out for j = 0, 1, 2; the Qd identity parts are added on the diagonal.
  //   Ppp' = Ppp + b0 (Ppv + Pvp) + b0^2 Pvv + v y^T + y v^T + qpp_i I
  //   Ppv' = c0 Ppv + c0 b0 Pvv + (c0 b1 v) w^T + hm v^T + qpv_i I,   Pvp' = Ppv'^T
  //   Pvv' = c0^2 Pvv + z v^T + v z^T + qvv_i I
  // One column j, with j a compile-time constant (the three calls below write the loop over j out, so
  // every column index is a constant).
  auto column = [&](auto j_constant) {
    constexpr int j = decltype(j_constant)::value;
    const V cvv = c0b0 * c.vv.col(j);
    const V e = V::Unit(j);
    c.pp.col(j) = c.pp.col(j) + b0 * (c.pv.col(j) + c.vp.col(j)) + b00 * c.vv.col(j) + (v * y(j) + y * v(j)) + qpp_i * e;
    c.pv.col(j) = c0 * c.pv.col(j) + cvv + gv * w(j) + hm * v(j) + qpv_i * e;
    c.vp.col(j) = c0 * c.vp.col(j) + cvv + w * gv(j) + v * hm(j) + qpv_i * e;
    c.vv.col(j) = c00 * c.vv.col(j) + (z * v(j) + v * z(j)) + qvv_i * e;
  };
  column(std::integral_constant<int, 0>{});
  column(std::integral_constant<int, 1>{});
  column(std::integral_constant<int, 2>{});
}

}  // namespace retro::belief
