#pragma once
// The immutable parameters of a serial 7-joint revolute arm (modified / Craig DH convention).
//
// Model / data split: ArmModel holds parameters only (DH table, inertials, limits, friction, the fixed
// flange / hand / TCP transforms, collision spheres). Every buffer an algorithm needs lives in ArmData
// (arm_data.hpp). Algorithms are free functions in kinematics.hpp, dynamics.hpp, friction.hpp and
// derivatives.hpp. Build a model with make_panda() (panda.hpp); then treat it as read-only. If you change
// an inertial or the payload, call update_derived(model) (or set_payload) before using it again.
//
// Frames (indices into ArmData::frame_rotation / frame_position, and the `link` argument of
// point_jacobian and LinkSphere::link):
//   0 = base (link 0), 1..7 = link i (the modified-DH frame of joint i, rotating with q_i),
//   8 = hand (origin at the flange, the flange frame rotated by -pi/4 about z), 9 = TCP.
// Joint i (1-based) rotates about the z axis of frame i.
//
// Scalar: double on the host, float for a microcontroller build, a dual number (dual.hpp) for
// automatic differentiation. Everything here is fixed-size; nothing allocates.
#include <array>
#include <cstdint>
#include <type_traits>

#include <Eigen/Core>

#include "retro/core/fixed_types.hpp"

namespace retro::model {

inline constexpr int kJoints = 7;
inline constexpr int kFrames = 10;       // base, links 1..7, hand, TCP
inline constexpr int kBaseFrame = 0;
inline constexpr int kHandFrame = 8;
inline constexpr int kTcpFrame = 9;
inline constexpr int kLinkSpheres = 16;  // collision spheres (see panda.hpp for the documented choice)

template <typename S>
using JointVec = Vec<S, kJoints>;

// Input parameters are written `const In<JointVec<S>>&`: the same type as `const JointVec<S>&`, but the
// scalar is deduced from the model alone, so that Eigen expressions (q + dt * qd) can be passed directly.
template <typename T>
using In = std::type_identity_t<T>;

// Status of the model algorithms. Every algorithm checks its inputs (finite) and, on failure, writes the
// documented safe output (zeros, or the identity pose) and returns the status; it never produces NaN.
enum class ModelStatus : std::uint8_t {
  ok = 0,
  non_finite_input,      // q, qd, qdd or tau contained NaN or infinity
  bad_link_index,        // point_jacobian: link outside 0..kFrames-1
  not_positive_definite, // Cholesky of the mass matrix failed (cannot happen for a valid model)
};

[[nodiscard]] constexpr const char* to_string(ModelStatus s) noexcept {
  switch (s) {
    case ModelStatus::ok: return "ok";
    case ModelStatus::non_finite_input: return "non_finite_input";
    case ModelStatus::bad_link_index: return "bad_link_index";
    case ModelStatus::not_positive_definite: return "not_positive_definite";
  }
  return "unknown";
}

// One row of the modified DH table: T_{i-1,i} = RotX(alpha) TransX(a) RotZ(theta_offset + q_i) TransZ(d).
template <typename S>
struct DhRow {
  S a = S(0);             // m
  S d = S(0);             // m
  S alpha = S(0);         // rad
  S theta_offset = S(0);  // rad
  S cos_alpha = S(1);     // derived: cos(alpha), exact for the Panda's 0 / +-pi/2
  S sin_alpha = S(0);     // derived: sin(alpha)
};

// Inertial parameters of one rigid body as identified: mass, centre of mass and the rotational inertia
// about the centre of mass, both in the body's own frame.
template <typename S>
struct Inertial {
  S mass = S(0);                                   // kg
  Vec3<S> com = Vec3<S>::Zero();                   // m, in the body frame
  Mat3<S> inertia_com = Mat3<S>::Zero();           // kg m^2, about the CoM, body-frame axes, symmetric
};

// The same body as the algorithms use it: about the frame ORIGIN. h = mass * com (first moment),
// inertia_origin = inertia_com - mass [com]x [com]x (parallel-axis theorem).
template <typename S>
struct BodyInertia {
  S mass = S(0);                              // kg
  Vec3<S> h = Vec3<S>::Zero();                // kg m
  Mat3<S> inertia_origin = Mat3<S>::Zero();   // kg m^2
  Mat<S, 6, 6> spatial = Mat<S, 6, 6>::Zero();  // [[I_o, [h]x], [[h]x^T, m 1]] (angular first)
};

// A rigid transform: x_parent = rotation * x_child + translation.
template <typename S>
struct Transform {
  Mat3<S> rotation = Mat3<S>::Identity();
  Vec3<S> translation = Vec3<S>::Zero();  // m
};

// A payload rigidly attached at the TCP (catching cup, net): expressed in the TCP frame.
template <typename S>
struct Payload {
  S mass = S(0.1);                          // kg (default: 0.1 kg point mass at the TCP)
  Vec3<S> com = Vec3<S>::Zero();            // m, TCP frame
  Mat3<S> inertia_com = Mat3<S>::Zero();    // kg m^2 about its CoM, TCP-frame axes
};

// A collision sphere rigidly attached to frame `link` (0..8, see the frame list above).
template <typename S>
struct LinkSphere {
  int link = 0;
  Vec3<S> center = Vec3<S>::Zero();  // m, in the frame of `link`
  S radius = S(0);                   // m
};

// Gaz et al. friction per joint: tau_f = p1 / (1 + exp(-p2 (qd + p3))) - p1 / (1 + exp(-p2 p3)).
template <typename S>
struct FrictionParams {
  JointVec<S> p1 = JointVec<S>::Zero();      // N m
  JointVec<S> p2 = JointVec<S>::Zero();      // s/rad
  JointVec<S> p3 = JointVec<S>::Zero();      // rad/s
  JointVec<S> offset = JointVec<S>::Zero();  // derived: p1 / (1 + exp(-p2 p3)), so tau_f(0) = 0
};

template <typename S>
struct ArmModel {
  std::array<DhRow<S>, kJoints> dh{};
  std::array<Inertial<S>, kJoints> link_inertial{};  // links 1..7 in their DH frames
  Inertial<S> hand_inertial{};                       // in the hand frame
  Payload<S> payload{};                              // in the TCP frame
  Transform<S> hand_in_link7{};                      // frame 8 in frame 7 (flange, then rotation)
  Transform<S> tcp_in_hand{};                        // frame 9 in frame 8
  Transform<S> flange_in_link7{};                    // the flange (DH row "flange") in frame 7
  Vec3<S> gravity = Vec3<S>(S(0), S(0), S(-9.81));   // m/s^2, base frame

  // Joint limits (rad, rad/s, rad/s^2, rad/s^3, N m, N m/s).
  JointVec<S> q_min = JointVec<S>::Zero();
  JointVec<S> q_max = JointVec<S>::Zero();
  JointVec<S> qd_max = JointVec<S>::Zero();
  JointVec<S> qdd_max = JointVec<S>::Zero();
  JointVec<S> jerk_max = JointVec<S>::Zero();
  JointVec<S> tau_max = JointVec<S>::Zero();
  JointVec<S> dtau_max = JointVec<S>::Zero();
  // Cartesian limits of the TCP.
  S tcp_speed_max = S(0);                  // m/s
  S tcp_acceleration_max = S(0);           // m/s^2
  S tcp_jerk_max = S(0);                   // m/s^3
  S tcp_angular_speed_max = S(0);          // rad/s
  S tcp_angular_acceleration_max = S(0);   // rad/s^2
  S tcp_angular_jerk_max = S(0);           // rad/s^3

  FrictionParams<S> friction{};
  std::array<LinkSphere<S>, kLinkSpheres> link_spheres{};

  // Derived by update_derived(): the bodies as the algorithms use them. body[6] is link 7 with the hand
  // and the payload rigidly attached (a composite body).
  std::array<BodyInertia<S>, kJoints> body{};
  Transform<S> tcp_in_link7{};  // hand_in_link7 * tcp_in_hand
};

namespace detail {
template <typename S>
__attribute__((always_inline)) inline Mat3<S> skew(const Vec3<S>& v) noexcept {
  Mat3<S> m;  // element by element: Eigen's comma initializer is left a call in large translation units
  m(0, 0) = S(0);
  m(0, 1) = -v(2);
  m(0, 2) = v(1);
  m(1, 0) = v(2);
  m(1, 1) = S(0);
  m(1, 2) = -v(0);
  m(2, 0) = -v(1);
  m(2, 1) = v(0);
  m(2, 2) = S(0);
  return m;
}
}  // namespace detail

// Origin-referenced inertia of a body given about its CoM (parallel-axis theorem), plus its 6x6 form.
template <typename S>
inline BodyInertia<S> body_inertia_from(const Inertial<S>& in) noexcept {
  BodyInertia<S> b;
  b.mass = in.mass;
  b.h = in.mass * in.com;
  const Mat3<S> c = detail::skew(in.com);
  b.inertia_origin = in.inertia_com - in.mass * (c * c);
  const Mat3<S> hx = detail::skew(b.h);
  b.spatial.template block<3, 3>(0, 0) = b.inertia_origin;
  b.spatial.template block<3, 3>(0, 3) = hx;
  b.spatial.template block<3, 3>(3, 0) = hx.transpose();
  b.spatial.template block<3, 3>(3, 3) = b.mass * Mat3<S>::Identity();
  return b;
}

// An inertial expressed in a child frame, re-expressed in its parent frame (x_parent = T x_child).
template <typename S>
inline Inertial<S> transform_inertial(const Transform<S>& t, const Inertial<S>& in) noexcept {
  Inertial<S> out;
  out.mass = in.mass;
  out.com = t.rotation * in.com + t.translation;
  out.inertia_com = t.rotation * in.inertia_com * t.rotation.transpose();
  return out;
}

// Sum of two inertials in the same frame (about the combined CoM). A massless sum stays massless.
template <typename S>
inline Inertial<S> combine_inertials(const Inertial<S>& x, const Inertial<S>& y) noexcept {
  Inertial<S> out;
  out.mass = x.mass + y.mass;
  if (!(out.mass > S(0))) return out;
  out.com = (x.mass * x.com + y.mass * y.com) / out.mass;
  const Vec3<S> dx = x.com - out.com;
  const Vec3<S> dy = y.com - out.com;
  const Mat3<S> sx = detail::skew(dx);
  const Mat3<S> sy = detail::skew(dy);
  out.inertia_com = x.inertia_com - x.mass * (sx * sx) + y.inertia_com - y.mass * (sy * sy);
  return out;
}

// Recomputes the derived members (cos/sin alpha, body inertias, composite link 7, tcp_in_link7,
// friction offsets) from the primary ones. Call after changing any primary parameter.
template <typename S>
inline void update_derived(ArmModel<S>& m) noexcept {
  using std::cos;
  using std::exp;
  using std::sin;
  for (int i = 0; i < kJoints; ++i) {
    auto& row = m.dh[static_cast<std::size_t>(i)];
    row.cos_alpha = cos(row.alpha);
    row.sin_alpha = sin(row.alpha);
    // Snap the exact values of 0 and +-pi/2 so that the Panda's rotations are exact permutations.
    using std::abs;
    if (abs(row.cos_alpha) < S(1e-6)) row.cos_alpha = S(0);
    if (abs(row.sin_alpha) < S(1e-6)) row.sin_alpha = S(0);
    if (abs(abs(row.cos_alpha) - S(1)) < S(1e-6)) row.cos_alpha = row.cos_alpha > S(0) ? S(1) : S(-1);
    if (abs(abs(row.sin_alpha) - S(1)) < S(1e-6)) row.sin_alpha = row.sin_alpha > S(0) ? S(1) : S(-1);
  }
  m.tcp_in_link7.rotation = m.hand_in_link7.rotation * m.tcp_in_hand.rotation;
  m.tcp_in_link7.translation = m.hand_in_link7.rotation * m.tcp_in_hand.translation + m.hand_in_link7.translation;
  for (int i = 0; i < kJoints - 1; ++i)
    m.body[static_cast<std::size_t>(i)] = body_inertia_from(m.link_inertial[static_cast<std::size_t>(i)]);
  Inertial<S> payload;
  payload.mass = m.payload.mass;
  payload.com = m.payload.com;
  payload.inertia_com = m.payload.inertia_com;
  const Inertial<S> hand7 = transform_inertial(m.hand_in_link7, m.hand_inertial);
  const Inertial<S> payload7 = transform_inertial(m.tcp_in_link7, payload);
  const Inertial<S> link7 = combine_inertials(combine_inertials(m.link_inertial[6], hand7), payload7);
  m.body[6] = body_inertia_from(link7);
  for (int i = 0; i < kJoints; ++i)
    m.friction.offset(i) = m.friction.p1(i) / (S(1) + exp(-m.friction.p2(i) * m.friction.p3(i)));
}

// Replaces the TCP payload and updates the composite link-7 body.
template <typename S>
inline void set_payload(ArmModel<S>& m, const Payload<S>& payload) noexcept {
  m.payload = payload;
  update_derived(m);
}

// Converts a model to another scalar type (e.g. double -> float, or double -> a dual number).
template <typename T, typename S>
inline ArmModel<T> model_cast(const ArmModel<S>& m) noexcept {
  ArmModel<T> r;
  auto cast_inertial = [](const Inertial<S>& in) {
    Inertial<T> o;
    o.mass = T(in.mass);
    o.com = in.com.template cast<T>();
    o.inertia_com = in.inertia_com.template cast<T>();
    return o;
  };
  auto cast_tf = [](const Transform<S>& t) {
    Transform<T> o;
    o.rotation = t.rotation.template cast<T>();
    o.translation = t.translation.template cast<T>();
    return o;
  };
  for (std::size_t i = 0; i < static_cast<std::size_t>(kJoints); ++i) {
    r.dh[i].a = T(m.dh[i].a);
    r.dh[i].d = T(m.dh[i].d);
    r.dh[i].alpha = T(m.dh[i].alpha);
    r.dh[i].theta_offset = T(m.dh[i].theta_offset);
    r.link_inertial[i] = cast_inertial(m.link_inertial[i]);
  }
  r.hand_inertial = cast_inertial(m.hand_inertial);
  r.payload.mass = T(m.payload.mass);
  r.payload.com = m.payload.com.template cast<T>();
  r.payload.inertia_com = m.payload.inertia_com.template cast<T>();
  r.hand_in_link7 = cast_tf(m.hand_in_link7);
  r.tcp_in_hand = cast_tf(m.tcp_in_hand);
  r.flange_in_link7 = cast_tf(m.flange_in_link7);
  r.gravity = m.gravity.template cast<T>();
  r.q_min = m.q_min.template cast<T>();
  r.q_max = m.q_max.template cast<T>();
  r.qd_max = m.qd_max.template cast<T>();
  r.qdd_max = m.qdd_max.template cast<T>();
  r.jerk_max = m.jerk_max.template cast<T>();
  r.tau_max = m.tau_max.template cast<T>();
  r.dtau_max = m.dtau_max.template cast<T>();
  r.tcp_speed_max = T(m.tcp_speed_max);
  r.tcp_acceleration_max = T(m.tcp_acceleration_max);
  r.tcp_jerk_max = T(m.tcp_jerk_max);
  r.tcp_angular_speed_max = T(m.tcp_angular_speed_max);
  r.tcp_angular_acceleration_max = T(m.tcp_angular_acceleration_max);
  r.tcp_angular_jerk_max = T(m.tcp_angular_jerk_max);
  r.friction.p1 = m.friction.p1.template cast<T>();
  r.friction.p2 = m.friction.p2.template cast<T>();
  r.friction.p3 = m.friction.p3.template cast<T>();
  for (std::size_t k = 0; k < static_cast<std::size_t>(kLinkSpheres); ++k) {
    r.link_spheres[k].link = m.link_spheres[k].link;
    r.link_spheres[k].center = m.link_spheres[k].center.template cast<T>();
    r.link_spheres[k].radius = T(m.link_spheres[k].radius);
  }
  update_derived(r);
  return r;
}

}  // namespace retro::model
