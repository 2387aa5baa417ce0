#pragma once
// Small structured operations shared by the model algorithms (internal; namespace detail).
//
// A modified-DH joint transform is T = RotX(alpha) TransX(a) RotZ(q) TransZ(d): rotation
// R = RotX(alpha) RotZ(q), translation p = (a, -sin(alpha) d, cos(alpha) d) (child origin in the parent).
// Applying R or R^T to a vector costs 8 multiplications instead of 9 + building R.
//
// The helpers accept a different scalar for model constants (MS) and state (S), so that a dual-number
// state multiplies plain-number model parameters at half the cost of dual * dual.
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_model.hpp"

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
inline Vec3<S> rot(const JointRotation<S, MS>& r, const Vec3<V>& v) noexcept {
  const S x = r.c * v(0) - r.s * v(1);
  const S y = r.s * v(0) + r.c * v(1);
  return Vec3<S>(x, r.ca * y - r.sa * v(2), r.sa * y + r.ca * v(2));
}

// R^T v (parent coordinates -> child coordinates).
template <typename S, typename MS, typename V>
inline Vec3<S> rot_t(const JointRotation<S, MS>& r, const Vec3<V>& v) noexcept {
  const S u1 = r.ca * v(1) + r.sa * v(2);
  const S u2 = r.ca * v(2) - r.sa * v(1);
  return Vec3<S>(r.c * v(0) + r.s * u1, r.c * u1 - r.s * v(0), u2);
}

template <typename S, typename MS>
inline Mat3<S> rot_matrix(const JointRotation<S, MS>& r) noexcept {
  Mat3<S> m;
  m << r.c, -r.s, S(0),               //
      r.ca * r.s, r.ca * r.c, S(-r.sa),  //
      r.sa * r.s, r.sa * r.c, S(r.ca);
  return m;
}

template <typename S, typename A, typename B>
inline Vec3<S> cross(const Vec3<A>& x, const Vec3<B>& y) noexcept {
  return Vec3<S>(x(1) * y(2) - x(2) * y(1), x(2) * y(0) - x(0) * y(2), x(0) * y(1) - x(1) * y(0));
}

// M x for a 3x3 model matrix and a state vector.
template <typename S, typename MS>
inline Vec3<S> mul(const Mat3<MS>& m, const Vec3<S>& x) noexcept {
  return Vec3<S>(m(0, 0) * x(0) + m(0, 1) * x(1) + m(0, 2) * x(2),
                 m(1, 0) * x(0) + m(1, 1) * x(1) + m(1, 2) * x(2),
                 m(2, 0) * x(0) + m(2, 1) * x(1) + m(2, 2) * x(2));
}

template <typename S, typename MS>
inline Vec3<MS> joint_translation(const DhRow<MS>& row) noexcept {
  return Vec3<MS>(row.a, -row.sin_alpha * row.d, row.cos_alpha * row.d);
}

template <typename S, typename MS>
inline JointRotation<S, MS> joint_rotation(const DhRow<MS>& row, const S& q) noexcept {
  using std::cos;
  using std::sin;
  JointRotation<S, MS> r;
  const S theta = q + row.theta_offset;
  r.c = cos(theta);
  r.s = sin(theta);
  r.ca = row.cos_alpha;
  r.sa = row.sin_alpha;
  return r;
}

}  // namespace retro::model::detail
