// The bridge from the plant to retro::model (firmware_core).
#include "arm_dynamics.hpp"

#include <array>

#if __has_include(<retro/model/derivatives.hpp>)
#define RETRO_SIM_HAVE_MODEL 1
#include <retro/model/arm_data.hpp>
#include <retro/model/arm_model.hpp>
#include <retro/model/derivatives.hpp>
#include <retro/model/dynamics.hpp>
#include <retro/model/friction.hpp>
#include <retro/model/kinematics.hpp>
#include <retro/model/panda.hpp>
#else
#define RETRO_SIM_HAVE_MODEL 0
#endif

namespace retro::sim::detail {

#if RETRO_SIM_HAVE_MODEL
struct ArmDynamics::Impl {
  retro::model::ArmModel<double> model = retro::model::make_panda<double>();
  retro::model::ArmData<double> data{};
};
#else
// Placeholder until retro::model lands: seven decoupled unit inertias, no gravity, no friction.
struct ArmDynamics::Impl {};
#endif

ArmDynamics::ArmDynamics() : impl_(std::make_unique<Impl>()) {
#if RETRO_SIM_HAVE_MODEL
  q_min_ = impl_->model.q_min;
  q_max_ = impl_->model.q_max;
  tau_max_ = impl_->model.tau_max;
  for (const auto& sp : impl_->model.link_spheres) spheres_.push_back({sp.link, sp.radius});
#else
  q_min_.setConstant(-2.8);
  q_max_.setConstant(2.8);
  tau_max_.setConstant(87.0);
  spheres_.push_back({7, 0.05});
#endif
}

ArmDynamics::~ArmDynamics() = default;

bool ArmDynamics::forward_dynamics(const JointVector& q, const JointVector& qd, const JointVector& tau,
                                   JointVector& qdd) {
#if RETRO_SIM_HAVE_MODEL
  return retro::model::aba(impl_->model, impl_->data, q, qd, tau, qdd) == retro::model::ModelStatus::ok;
#else
  (void)q;
  (void)qd;
  qdd = tau;
  return true;
#endif
}

void ArmDynamics::friction_derivative(const JointVector& qd, JointVector& d) {
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::friction_torque_derivative(impl_->model, qd, d);
#else
  (void)qd;
  d.setZero();
#endif
}

void ArmDynamics::gravity(const JointVector& q, JointVector& g) {
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::gravity_torque(impl_->model, impl_->data, q, g);
#else
  (void)q;
  g.setZero();
#endif
}

void ArmDynamics::friction(const JointVector& qd, JointVector& tau_f) {
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::friction_torque(impl_->model, qd, tau_f);
#else
  (void)qd;
  tau_f.setZero();
#endif
}

void ArmDynamics::tcp(const JointVector& q, const JointVector& qd, Eigen::Vector3d& p, Eigen::Vector3d& v) {
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  p = impl_->data.tcp_position;
  Eigen::Matrix<double, 3, 7> jp;
  (void)retro::model::tcp_position_jacobian(impl_->model, impl_->data, q, jp);
  v.noalias() = jp * qd;
#else
  p = Eigen::Vector3d(0.5 + 0.1 * q(0), 0.1 * q(1), 0.5 + 0.1 * q(2));
  v = Eigen::Vector3d(0.1 * qd(0), 0.1 * qd(1), 0.1 * qd(2));
#endif
}

void ArmDynamics::tcp_pose(const JointVector& q, Eigen::Vector3d& p, Eigen::Matrix3d& r) {
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  p = impl_->data.tcp_position;
  r = impl_->data.tcp_rotation;
#else
  Eigen::Vector3d v;
  tcp(q, JointVector::Zero(), p, v);
  r.setIdentity();
#endif
}

void ArmDynamics::sphere_centers(const JointVector& q, std::vector<Eigen::Vector3d>& centers) {
  centers.resize(spheres_.size());
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  std::array<Eigen::Vector3d, retro::model::kLinkSpheres> c;
  retro::model::link_sphere_centers(impl_->model, impl_->data, c);
  for (std::size_t k = 0; k < c.size(); ++k) centers[k] = c[k];
#else
  Eigen::Vector3d v;
  tcp(q, JointVector::Zero(), centers[0], v);
#endif
}

void ArmDynamics::kinematics(const JointVector& q, Eigen::Vector3d& p, Eigen::Matrix3d& r,
                             std::vector<Eigen::Vector3d>& centers) {
#if RETRO_SIM_HAVE_MODEL
  centers.resize(spheres_.size());
  (void)retro::model::forward_kinematics(impl_->model, impl_->data, q);
  p = impl_->data.tcp_position;
  r = impl_->data.tcp_rotation;
  std::array<Eigen::Vector3d, retro::model::kLinkSpheres> c;
  retro::model::link_sphere_centers(impl_->model, impl_->data, c);
  for (std::size_t k = 0; k < c.size(); ++k) centers[k] = c[k];
#else
  tcp_pose(q, p, r);
  sphere_centers(q, centers);
#endif
}

void ArmDynamics::forward_dynamics_derivatives(const JointVector& q, const JointVector& qd, const JointVector& tau,
                                               Eigen::Matrix<double, 7, 7>& dq, Eigen::Matrix<double, 7, 7>& dqd,
                                               Eigen::Matrix<double, 7, 7>& dtau) {
#if RETRO_SIM_HAVE_MODEL
  (void)retro::model::aba_derivatives(impl_->model, impl_->data, q, qd, tau, dq, dqd, dtau);
#else
  (void)q;
  (void)qd;
  (void)tau;
  dq.setZero();
  dqd.setZero();
  dtau.setIdentity();
#endif
}

}  // namespace retro::sim::detail
