#pragma once
// Forward kinematics, the TCP Jacobians, Jdot*qd, point Jacobians and the collision-sphere centres.
//
// All results are in the base frame. Jacobians are geometric: linear rows (d p / dt) first, then the
// angular velocity rows. Failure mode (all functions): a non-finite q or qd returns
// ModelStatus::non_finite_input and writes zeros to the explicit outputs (identity rotations for poses)
// so that nothing downstream sees a NaN.
#include <array>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/spatial.hpp"

namespace retro::model {

namespace detail {
template <typename S>
inline void reset_frames(ArmData<S>& data) noexcept {
  for (int k = 0; k < kFrames; ++k) {
    data.frame_rotation[static_cast<std::size_t>(k)].setIdentity();
    data.frame_position[static_cast<std::size_t>(k)].setZero();
  }
  data.tcp_position.setZero();
  data.tcp_rotation.setIdentity();
  data.flange_position.setZero();
  data.flange_rotation.setIdentity();
}
}  // namespace detail

namespace detail {
// The joint rotations (cos and sin of q_i + theta_offset_i, cos and sin of alpha_i) of every joint: the
// one place the model algorithms evaluate the trigonometric functions of q, so that algorithms run
// together at the same q (aba_with_kinematics, aba_derivatives) evaluate them once.
template <typename S>
inline void joint_rotations(const ArmModel<S>& model, const JointVec<S>& q,
                            std::array<JointRotation<S, S>, kJoints>& rotations) noexcept {
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    rotations[k] = joint_rotation<S, S>(model.dh[k], q(i));
  }
}

// forward_kinematics from the joint rotations (finite): rotation_of(k) gives joint k's JointRotation
// (computed there, so that the trigonometric calls overlap the frame products, or looked up).
template <typename S, typename RotationOf>
inline void forward_kinematics_kernel(const ArmModel<S>& model, ArmData<S>& data, RotationOf&& rotation_of) noexcept {
  data.frame_rotation[0].setIdentity();
  data.frame_position[0].setZero();
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const DhRow<S>& row = model.dh[k];
    const Mat3<S>& rp = data.frame_rotation[k];
    // B = R_parent RotX(alpha): column 0 unchanged, columns 1, 2 mixed.
    const Vec3<S> b0 = rp.col(0);
    const Vec3<S> b1 = row.cos_alpha * rp.col(1) + row.sin_alpha * rp.col(2);
    const Vec3<S> b2 = row.cos_alpha * rp.col(2) - row.sin_alpha * rp.col(1);
    const JointRotation<S, S> jr = rotation_of(k);
    const S c = jr.c;
    const S s = jr.s;
    Mat3<S>& r = data.frame_rotation[k + 1];
    r.col(0) = c * b0 + s * b1;
    r.col(1) = c * b1 - s * b0;
    r.col(2) = b2;
    data.frame_position[k + 1] = data.frame_position[k] + row.a * b0 + row.d * b2;
  }
  const Mat3<S>& r7 = data.frame_rotation[7];
  const Vec3<S>& p7 = data.frame_position[7];
  data.flange_rotation = r7 * model.flange_in_link7.rotation;
  data.flange_position = p7 + r7 * model.flange_in_link7.translation;
  data.frame_rotation[kHandFrame] = r7 * model.hand_in_link7.rotation;
  data.frame_position[kHandFrame] = p7 + r7 * model.hand_in_link7.translation;
  data.frame_rotation[kTcpFrame] = r7 * model.tcp_in_link7.rotation;
  data.frame_position[kTcpFrame] = p7 + r7 * model.tcp_in_link7.translation;
  data.tcp_rotation = data.frame_rotation[kTcpFrame];
  data.tcp_position = data.frame_position[kTcpFrame];
}
}  // namespace detail

// Fills data.frame_rotation/frame_position for all kFrames frames (base, links 1..7, hand, TCP),
// data.tcp_position, data.tcp_rotation, data.flange_position, data.flange_rotation.
// Failure: non-finite q -> non_finite_input, every frame reset to the identity at the origin.
template <typename S>
inline ModelStatus forward_kinematics(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q) noexcept {
  if (!all_finite(q)) {
    detail::reset_frames(data);
    return ModelStatus::non_finite_input;
  }
  detail::forward_kinematics_kernel(model, data, [&](std::size_t k) { return detail::joint_rotation<S, S>(model.dh[k], q(static_cast<int>(k))); });
  return ModelStatus::ok;
}

// Jacobian (3 x 7) of the base-frame position of a point fixed in frame `link` (p_link in that frame's
// coordinates, m). Uses the frames of the LAST forward_kinematics call. Joints that do not move `link`
// give zero columns (joint j moves frames j..9).
// Failure: link outside 0..kFrames-1 -> bad_link_index; non-finite p_link -> non_finite_input; Jp = 0.
template <typename S>
inline ModelStatus point_jacobian(const ArmModel<S>& model, const ArmData<S>& data, int link, const In<Vec3<S>>& p_link,
                                  Mat<S, 3, kJoints>& jp) noexcept {
  (void)model;
  jp.setZero();
  if (link < 0 || link >= kFrames) return ModelStatus::bad_link_index;
  if (!all_finite(p_link)) return ModelStatus::non_finite_input;
  const auto l = static_cast<std::size_t>(link);
  const Vec3<S> p = data.frame_position[l] + data.frame_rotation[l] * p_link;
  const int moving = link < kJoints ? link : kJoints;
  for (int j = 0; j < moving; ++j) {
    const auto k = static_cast<std::size_t>(j + 1);
    const Vec3<S> z = data.frame_rotation[k].col(2);
    jp.col(j) = z.cross(p - data.frame_position[k]);
  }
  return ModelStatus::ok;
}

// Geometric TCP Jacobian (6 x 7, linear rows first, base frame). Runs forward_kinematics(q) first.
// Failure: non-finite q -> non_finite_input, J = 0.
template <typename S>
inline ModelStatus tcp_jacobian(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                Mat<S, 6, kJoints>& j) noexcept {
  const ModelStatus st = forward_kinematics(model, data, q);
  if (st != ModelStatus::ok) {
    j.setZero();
    return st;
  }
  const Vec3<S>& p = data.tcp_position;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i + 1);
    const Vec3<S> z = data.frame_rotation[k].col(2);
    j.template block<3, 1>(0, i) = z.cross(p - data.frame_position[k]);
    j.template block<3, 1>(3, i) = z;
  }
  return ModelStatus::ok;
}

// d tcp_position / dq (3 x 7, base frame): the derivative of the TCP position with respect to q.
// Runs forward_kinematics(q) first. Failure: non-finite q -> non_finite_input, Jp = 0.
template <typename S>
inline ModelStatus tcp_position_jacobian(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                         Mat<S, 3, kJoints>& jp) noexcept {
  const ModelStatus st = forward_kinematics(model, data, q);
  if (st != ModelStatus::ok) {
    jp.setZero();
    return st;
  }
  const Vec3<S>& p = data.tcp_position;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i + 1);
    jp.col(i) = data.frame_rotation[k].col(2).cross(p - data.frame_position[k]);
  }
  return ModelStatus::ok;
}

// Jdot(q, qd) qd of the TCP (6: linear, then angular; base frame): the TCP's classical acceleration when
// qdd = 0, so that [a_tcp; omega_dot_tcp] = J qdd + jdot_qd. Runs forward_kinematics(q) first.
// Failure: non-finite q or qd -> non_finite_input, jdot_qd = 0.
template <typename S>
inline ModelStatus tcp_jacobian_dot_times_qd(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                             const In<JointVec<S>>& qd, Vec<S, 6>& jdot_qd) noexcept {
  if (!all_finite(qd)) {
    detail::reset_frames(data);
    jdot_qd.setZero();
    return ModelStatus::non_finite_input;
  }
  const ModelStatus st = forward_kinematics(model, data, q);
  if (st != ModelStatus::ok) {
    jdot_qd.setZero();
    return st;
  }
  // Local-frame recursion: angular velocity w, angular acceleration wd, linear acceleration a of the origin.
  Vec3<S> w = Vec3<S>::Zero();
  Vec3<S> wd = Vec3<S>::Zero();
  Vec3<S> a = Vec3<S>::Zero();
  for (int i = 0; i < kJoints; ++i) {
    const auto& row = model.dh[static_cast<std::size_t>(i)];
    const auto r = detail::joint_rotation<S, S>(row, q(i));
    const Vec3<S> p = detail::joint_translation<S, S>(row);
    const Vec3<S> ap = a + wd.cross(p) + w.cross(w.cross(p));
    a = detail::rot_t(r, ap);
    const Vec3<S> wc = detail::rot_t(r, w);
    wd = detail::rot_t(r, wd) + Vec3<S>(wc(1) * qd(i), -wc(0) * qd(i), S(0));
    w = wc + Vec3<S>(S(0), S(0), qd(i));
  }
  const Vec3<S>& rt = model.tcp_in_link7.translation;
  const Vec3<S> a_tcp = a + wd.cross(rt) + w.cross(w.cross(rt));
  const Mat3<S>& r7 = data.frame_rotation[7];
  jdot_qd.template head<3>() = r7 * a_tcp;
  jdot_qd.template tail<3>() = r7 * wd;
  return ModelStatus::ok;
}

// Base-frame centres of model.link_spheres, from the LAST forward_kinematics call. Radii: model.link_spheres.
template <typename S>
inline void link_sphere_centers(const ArmModel<S>& model, const ArmData<S>& data,
                                std::array<Vec3<S>, kLinkSpheres>& centers) noexcept {
  for (int k = 0; k < kLinkSpheres; ++k) {
    const auto& sp = model.link_spheres[static_cast<std::size_t>(k)];
    const int link = sp.link < 0 ? 0 : (sp.link >= kFrames ? kFrames - 1 : sp.link);
    const auto l = static_cast<std::size_t>(link);
    centers[static_cast<std::size_t>(k)] = data.frame_position[l] + data.frame_rotation[l] * sp.center;
  }
}

}  // namespace retro::model
