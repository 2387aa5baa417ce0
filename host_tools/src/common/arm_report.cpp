// The arm model at one state (see retro_tools/arm_report.hpp).
#include "retro_tools/arm_report.hpp"

#include <memory>

#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace retro::tools {

bool arm_report(const model::JointVec<double>& q, const model::JointVec<double>& qd, const model::JointVec<double>& tau,
                const model::JointVec<double>& qdd, ArmReport& r) {
  using model::ModelStatus;
  const auto arm = model::make_panda<double>();
  auto data = std::make_unique<model::ArmData<double>>();
  if (model::tcp_jacobian(arm, *data, q, r.jacobian) != ModelStatus::ok) return false;
  r.frame_position = data->frame_position;
  r.frame_rotation = data->frame_rotation;
  r.tcp_position = data->tcp_position;
  r.tcp_rotation = data->tcp_rotation;
  return model::tcp_jacobian_dot_times_qd(arm, *data, q, qd, r.jacobian_dot_qd) == ModelStatus::ok &&
         model::crba(arm, *data, q, r.mass_matrix) == ModelStatus::ok &&
         model::gravity_torque(arm, *data, q, r.gravity) == ModelStatus::ok &&
         model::coriolis_torque(arm, *data, q, qd, r.coriolis) == ModelStatus::ok &&
         model::aba(arm, *data, q, qd, tau, r.qdd) == ModelStatus::ok &&
         model::rnea(arm, *data, q, qd, qdd, r.rnea_tau) == ModelStatus::ok &&
         model::friction_torque(arm, qd, r.friction) == ModelStatus::ok &&
         model::rnea_derivatives(arm, *data, q, qd, qdd, r.dtau_dq, r.dtau_dqd) == ModelStatus::ok &&
         model::aba_derivatives(arm, *data, q, qd, tau, r.dqdd_dq, r.dqdd_dqd, r.dqdd_dtau) == ModelStatus::ok;
}

}  // namespace retro::tools
