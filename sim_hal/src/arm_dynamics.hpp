#pragma once
// Internal: the one place where sim_hal calls the firmware_core arm model (retro::model). The plant
// integrates exactly these functions.
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "retro/sim/plant_config.hpp"

namespace retro::sim::detail {

struct LinkSphere {
  int link = 0;       // link index the sphere is attached to
  double radius_m = 0.0;
};

class ArmDynamics {
 public:
  ArmDynamics();
  ~ArmDynamics();
  ArmDynamics(const ArmDynamics&) = delete;
  ArmDynamics& operator=(const ArmDynamics&) = delete;

  [[nodiscard]] const JointVector& q_min() const noexcept { return q_min_; }
  [[nodiscard]] const JointVector& q_max() const noexcept { return q_max_; }
  [[nodiscard]] const JointVector& tau_max() const noexcept { return tau_max_; }
  [[nodiscard]] const std::vector<LinkSphere>& spheres() const noexcept { return spheres_; }

  // qdd = M^-1 (tau - C qd - g); friction is NOT included (the caller subtracts it from tau).
  // Returns false when the model reports a failure (non-finite input).
  bool forward_dynamics(const JointVector& q, const JointVector& qd, const JointVector& tau, JointVector& qdd);
  void gravity(const JointVector& q, JointVector& g);
  void friction(const JointVector& qd, JointVector& tau_f);
  void friction_derivative(const JointVector& qd, JointVector& dtau_f_dqd);  // diagonal of d tau_f / d qd
  // TCP position and linear velocity (base frame).
  void tcp(const JointVector& q, const JointVector& qd, Eigen::Vector3d& p, Eigen::Vector3d& v);
  void tcp_pose(const JointVector& q, Eigen::Vector3d& p, Eigen::Matrix3d& r);
  // TCP pose and link sphere centres from one forward-kinematics pass.
  void kinematics(const JointVector& q, Eigen::Vector3d& p, Eigen::Matrix3d& r, std::vector<Eigen::Vector3d>& centers);
  // Link sphere centres (base frame), one per spheres() entry.
  void sphere_centers(const JointVector& q, std::vector<Eigen::Vector3d>& centers);
  // J^T F of a force F (N, base frame) at the point p_link (m, in frame `link`'s coordinates).
  void force_torque(const JointVector& q, int link, const Eigen::Vector3d& p_link, const Eigen::Vector3d& force,
                    JointVector& tau);
  // Replace the TCP payload's mass (kg; point mass at the TCP): M, C and g change with it.
  void set_payload_mass(double mass_kg);
  [[nodiscard]] double payload_mass() const;
  // Partial derivatives of forward_dynamics (ABA derivatives).
  void forward_dynamics_derivatives(const JointVector& q, const JointVector& qd, const JointVector& tau,
                                    Eigen::Matrix<double, 7, 7>& dq, Eigen::Matrix<double, 7, 7>& dqd,
                                    Eigen::Matrix<double, 7, 7>& dtau);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  JointVector q_min_, q_max_, tau_max_;
  std::vector<LinkSphere> spheres_;
};

}  // namespace retro::sim::detail
