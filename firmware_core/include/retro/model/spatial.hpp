#pragma once
// Small structured operations shared by the model algorithms (internal; namespace detail).
//
// A modified-DH joint transform is T = RotX(alpha) TransX(a) RotZ(q) TransZ(d): rotation
// R = RotX(alpha) RotZ(q), translation p = (a, -sin(alpha) d, cos(alpha) d) (child origin in the parent).
// Applying R or R^T to a vector costs 8 multiplications instead of 9 + building R.
//
// The helpers accept a different scalar for model constants (MS) and state (S), so that a dual-number
// state multiplies plain-number model parameters at half the cost of dual * dual.
#include <cmath>
#include <type_traits>

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_model.hpp"

// The helpers are forced inline: they are a few multiplications each, and in large translation units
// GCC stops inlining them (--param inline-unit-growth), leaving a call per cross product.
#define RETRO_MODEL_INLINE __attribute__((always_inline)) inline

namespace retro::model::detail {

template <typename S, typename MS>
struct JointRotation {
  S c = S(1);     // cos(q + theta_offset)
  S s = S(0);     // sin(q + theta_offset)
  MS ca = MS(1);  // cos(alpha)
  MS sa = MS(0);  // sin(alpha)
};

// R v (child coordinates -> parent coordinates).
template <typename S, typename MS, typename V>
RETRO_MODEL_INLINE Vec3<S> rot(const JointRotation<S, MS>& r, const Vec3<V>& v) noexcept {
  const S x = r.c * v(0) - r.s * v(1);
  const S y = r.s * v(0) + r.c * v(1);
  return Vec3<S>(x, r.ca * y - r.sa * v(2), r.sa * y + r.ca * v(2));
}

// R^T v (parent coordinates -> child coordinates).
template <typename S, typename MS, typename V>
RETRO_MODEL_INLINE Vec3<S> rot_t(const JointRotation<S, MS>& r, const Vec3<V>& v) noexcept {
  const S u1 = r.ca * v(1) + r.sa * v(2);
  const S u2 = r.ca * v(2) - r.sa * v(1);
  return Vec3<S>(r.c * v(0) + r.s * u1, r.c * u1 - r.s * v(0), u2);
}

template <typename S, typename MS>
RETRO_MODEL_INLINE Mat3<S> rot_matrix(const JointRotation<S, MS>& r) noexcept {
  Mat3<S> m;
  m << r.c, -r.s, S(0),               //
      r.ca * r.s, r.ca * r.c, S(-r.sa),  //
      r.sa * r.s, r.sa * r.c, S(r.ca);
  return m;
}

template <typename S, typename A, typename B>
RETRO_MODEL_INLINE Vec3<S> cross(const Vec3<A>& x, const Vec3<B>& y) noexcept {
  return Vec3<S>(x(1) * y(2) - x(2) * y(1), x(2) * y(0) - x(0) * y(2), x(0) * y(1) - x(1) * y(0));
}

// M x for a 3x3 model matrix and a state vector.
template <typename S, typename MS>
RETRO_MODEL_INLINE Vec3<S> mul(const Mat3<MS>& m, const Vec3<S>& x) noexcept {
  return Vec3<S>(m(0, 0) * x(0) + m(0, 1) * x(1) + m(0, 2) * x(2),
                 m(1, 0) * x(0) + m(1, 1) * x(1) + m(1, 2) * x(2),
                 m(2, 0) * x(0) + m(2, 1) * x(1) + m(2, 2) * x(2));
}

// A symmetric 3x3 matrix by its six distinct entries (the articulated inertias of aba: computing
// only these keeps them exactly symmetric and skips the three duplicate entries of each product).
template <typename S>
struct Sym3 {
  S xx = S(0), xy = S(0), xz = S(0), yy = S(0), yz = S(0), zz = S(0);
};

template <typename S, typename MS>
RETRO_MODEL_INLINE Vec3<MS> joint_translation(const DhRow<MS>& row) noexcept {
  return Vec3<MS>(row.a, -row.sin_alpha * row.d, row.cos_alpha * row.d);
}

// sin and cos of x together, for double: a Cody-Waite reduction by pi/2 (pi/2 split into 33 + 53 bits,
// exact products for the quadrants the joint angles reach) and fdlibm's minimax kernels on
// [-pi/4, pi/4] (within 1 ulp of glibc's sin and cos over joint angles, measured on 10^7 samples). Why
// not the library's: the model algorithms evaluate 7 of each per call, and glibc's are calls of about
// twice the time that cannot overlap; these are inline, branch-free and the same bits on every
// platform. |x| >= 1e5 (no joint angle) falls back to std::sin / std::cos.
RETRO_MODEL_INLINE void sin_cos(double x, double& s, double& c) noexcept {
  using std::abs;
  if (!(abs(x) < 1e5)) {
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  constexpr double kInvPio2 = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079632673412561417e+00;  // the first 33 bits of pi/2
  constexpr double kPio2Lo = 6.07710050650619224932e-11;  // pi/2 - kPio2Hi
  constexpr double kRound = 6755399441055744.0;            // 1.5 * 2^52: adding and subtracting rounds to an integer
  const double fn = (x * kInvPio2 + kRound) - kRound;
  const double y = (x - fn * kPio2Hi) - fn * kPio2Lo;
  const double z = y * y;
  constexpr double kS1 = -1.66666666666666324348e-01, kS2 = 8.33333333332248946124e-03,
                   kS3 = -1.98412698298579493134e-04, kS4 = 2.75573137070700676789e-06,
                   kS5 = -2.50507602534068634195e-08, kS6 = 1.58969099521155010221e-10;
  constexpr double kC1 = 4.16666666666666019037e-02, kC2 = -1.38888888888741095749e-03,
                   kC3 = 2.48015872894767294178e-05, kC4 = -2.75573143513906633035e-07,
                   kC5 = 2.08757232129817482790e-09, kC6 = -1.13596475577881948265e-11;
  const double rs = kS2 + z * (kS3 + z * (kS4 + z * (kS5 + z * kS6)));
  const double v[2] = {y + (z * y) * (kS1 + z * rs),  // sin y
                       [&] {                          // cos y (fdlibm's compensated form)
                         const double rc = z * (kC1 + z * (kC2 + z * (kC3 + z * (kC4 + z * (kC5 + z * kC6)))));
                         const double hz = 0.5 * z;
                         const double w = 1.0 - hz;
                         return w + (((1.0 - w) - hz) + z * rc);
                       }()};
  // Quadrant q = fn mod 4: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s); by table lookups, no branch.
  const unsigned q = static_cast<unsigned>(static_cast<long long>(fn)) & 3u;
  constexpr double kSign[2] = {1.0, -1.0};
  s = v[q & 1u] * kSign[(q >> 1) & 1u];
  c = v[(q & 1u) ^ 1u] * kSign[((q + 1u) >> 1) & 1u];
}

template <typename S, typename MS>
RETRO_MODEL_INLINE JointRotation<S, MS> joint_rotation(const DhRow<MS>& row, const S& q) noexcept {
  using std::cos;
  using std::sin;
  JointRotation<S, MS> r;
  const S theta = q + row.theta_offset;
  if constexpr (std::is_same_v<S, double>) {
    sin_cos(theta, r.s, r.c);
  } else {
    r.c = cos(theta);
    r.s = sin(theta);
  }
  r.ca = row.cos_alpha;
  r.sa = row.sin_alpha;
  return r;
}

}  // namespace retro::model::detail
