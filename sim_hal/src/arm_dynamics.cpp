// The bridge from the plant to retro::model (firmware_core).
#include "arm_dynamics.hpp"

#include <array>

#include <retro/model/arm_data.hpp>
#include <retro/model/arm_model.hpp>
#include <retro/model/derivatives.hpp>
#include <retro/model/dynamics.hpp>
#include <retro/model/friction.hpp>
#include <retro/model/kinematics.hpp>
#include <retro/model/panda.hpp>

namespace retro::sim::detail {

struct ArmDynamics::Impl {
  retro::model::ArmModel<double> model = retro::model::make_panda<double>();
  retro::model::ArmData<double> data{};
};

ArmDynamics::ArmDynamics() : impl_(std::make_unique<Impl>()) {
  q_min_ = impl_->model.q_min;
  q_max_ = impl_->model.q_max;
  tau_max_ = impl_->model.tau_max;
  for (const auto& sp : impl_->model.link_spheres) spheres_.push_back({sp.link, sp.radius});
}

ArmDynamics::~ArmDynamics() = default;

bool ArmDynamics::forward_dynamics(const JointVector& q, const JointVector& qd, const JointVector& tau,
                                   JointVector& qdd) {
  return retro::model::aba(impl_->model, impl_->data, q, qd, tau, qdd) == retro::model::ModelStatus::ok;
}

void ArmDynamics::friction_derivative(const JointVector& qd, JointVector& d) {
  (void)retro::model::friction_torque_derivative(impl_->model, qd, d);
}

void ArmDynamics::gravity(const JointVector& q, JointVector& g) {
  (void)retro::model::gravity_torque(impl_->model, impl_->data, q, g);
}

void ArmDynamics::friction(const JointVector& qd, JointVector& tau_f) {
  (void)retro::model::friction_torque(impl_->model, qd, tau_f);
}

void ArmDynamics::tcp(const JointVector& q, const JointVector& qd, Eigen::Vector3d& p, Eigen::Vector3d& v) {
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  p = impl_->data.tcp_position;
  Eigen::Matrix<double, 3, 7> jp;
  (void)retro::model::tcp_position_jacobian(impl_->model, impl_->data, q, jp);
  v.noalias() = jp * qd;
}

void ArmDynamics::tcp_pose(const JointVector& q, Eigen::Vector3d& p, Eigen::Matrix3d& r) {
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  p = impl_->data.tcp_position;
  r = impl_->data.tcp_rotation;
}

void ArmDynamics::sphere_centers(const JointVector& q, std::vector<Eigen::Vector3d>& centers) {
  centers.resize(spheres_.size());
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  std::array<Eigen::Vector3d, retro::model::kLinkSpheres> c;
  retro::model::link_sphere_centers(impl_->model, impl_->data, c);
  for (std::size_t k = 0; k < c.size(); ++k) centers[k] = c[k];
}

void ArmDynamics::kinematics(const JointVector& q, Eigen::Vector3d& p, Eigen::Matrix3d& r,
                             std::vector<Eigen::Vector3d>& centers) {
  centers.resize(spheres_.size());
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  p = impl_->data.tcp_position;
  r = impl_->data.tcp_rotation;
  std::array<Eigen::Vector3d, retro::model::kLinkSpheres> c;
  retro::model::link_sphere_centers(impl_->model, impl_->data, c);
  for (std::size_t k = 0; k < c.size(); ++k) centers[k] = c[k];
}

void ArmDynamics::force_torque(const JointVector& q, int link, const Eigen::Vector3d& p_link,
                               const Eigen::Vector3d& force, JointVector& tau) {
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  Eigen::Matrix<double, 3, 7> jp;
  (void)retro::model::point_jacobian(impl_->model, impl_->data, link, p_link, jp);
  tau.noalias() = jp.transpose() * force;
}

void ArmDynamics::set_payload_mass(double mass_kg) {
  retro::model::Payload<double> p = impl_->model.payload;
  p.mass = mass_kg;
  retro::model::set_payload(impl_->model, p);
}

double ArmDynamics::payload_mass() const { return impl_->model.payload.mass; }

void ArmDynamics::forward_dynamics_derivatives(const JointVector& q, const JointVector& qd, const JointVector& tau,
                                               Eigen::Matrix<double, 7, 7>& dq, Eigen::Matrix<double, 7, 7>& dqd,
                                               Eigen::Matrix<double, 7, 7>& dtau) {
  (void)retro::model::aba_derivatives(impl_->model, impl_->data, q, qd, tau, dq, dqd, dtau);
}

}  // namespace retro::sim::detail
