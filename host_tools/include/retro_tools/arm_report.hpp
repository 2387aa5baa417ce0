#pragma once
// The arm model at one state, every quantity `retro model` prints and the Python module's model()
// returns: forward kinematics, the TCP Jacobian and its Jdot qd, M, g, C qd, ABA, RNEA, friction and the
// RNEA and ABA derivatives, from the firmware's model (retro/model/).
#include <array>

#include "retro/model/arm_model.hpp"

namespace retro::tools {

struct ArmReport {
  std::array<Vec3<double>, model::kFrames> frame_position{};  // m, base frame (base, links 1..7, hand, TCP)
  std::array<Mat3<double>, model::kFrames> frame_rotation{};
  Vec3<double> tcp_position = Vec3<double>::Zero();
  Mat3<double> tcp_rotation = Mat3<double>::Identity();
  Mat<double, 6, model::kJoints> jacobian = Mat<double, 6, model::kJoints>::Zero();  // linear rows first
  Vec<double, 6> jacobian_dot_qd = Vec<double, 6>::Zero();
  Mat<double, model::kJoints, model::kJoints> mass_matrix = Mat<double, model::kJoints, model::kJoints>::Identity();
  model::JointVec<double> gravity = model::JointVec<double>::Zero();   // holding torque g(q), N m
  model::JointVec<double> coriolis = model::JointVec<double>::Zero();  // C(q, qd) qd, N m
  model::JointVec<double> qdd = model::JointVec<double>::Zero();       // ABA for tau (no friction), rad/s^2
  model::JointVec<double> rnea_tau = model::JointVec<double>::Zero();  // inverse dynamics for qdd, N m
  model::JointVec<double> friction = model::JointVec<double>::Zero();  // friction torque at qd, N m
  Mat<double, model::kJoints, model::kJoints> dtau_dq, dtau_dqd;            // RNEA at (q, qd, qdd)
  Mat<double, model::kJoints, model::kJoints> dqdd_dq, dqdd_dqd, dqdd_dtau;  // ABA at (q, qd, tau)
};

// False when the model rejected the input (a non-finite element); the report is then not meaningful.
[[nodiscard]] bool arm_report(const model::JointVec<double>& q, const model::JointVec<double>& qd,
                              const model::JointVec<double>& tau, const model::JointVec<double>& qdd, ArmReport& out);

}  // namespace retro::tools
