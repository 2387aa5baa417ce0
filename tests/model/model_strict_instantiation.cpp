// Instantiates every model algorithm for double and float in one translation unit compiled with
// -fno-exceptions -fno-rtti -Wshadow -Wconversion -Wsign-conversion (see CMakeLists.txt): the header
// check only includes the headers, this proves the template bodies are clean under the firmware flags.
#include <array>

#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace {
template <typename S>
S run_everything() {
  using namespace retro::model;
  static ArmData<S> data;  // static: large workspace off the stack
  const ArmModel<S> model = make_panda<S>();
  const JointVec<S> q = panda_home<S>();
  const JointVec<S> qd = JointVec<S>::Constant(S(0.25));
  const JointVec<S> tau = JointVec<S>::Constant(S(1));
  retro::Mat<S, 6, kJoints> j;
  retro::Mat<S, 3, kJoints> jp;
  retro::Vec<S, 6> jd;
  JointVec<S> out;
  retro::Mat<S, kJoints, kJoints> m, a, b, c;
  std::array<retro::Vec3<S>, kLinkSpheres> centres;
  S sum = S(0);
  forward_kinematics(model, data, q);
  link_sphere_centers(model, data, centres);
  sum += centres[3].sum();
  point_jacobian(model, data, 3, retro::Vec3<S>::Zero(), jp);
  sum += jp.sum();
  tcp_jacobian(model, data, q, j);
  sum += j.sum();
  tcp_position_jacobian(model, data, q, jp);
  sum += jp.sum();
  tcp_jacobian_dot_times_qd(model, data, q, qd, jd);
  sum += jd.sum();
  rnea(model, data, q, qd, qd, out);
  sum += out.sum();
  gravity_torque(model, data, q, out);
  sum += out.sum();
  coriolis_torque(model, data, q, qd, out);
  sum += out.sum();
  crba(model, data, q, m);
  sum += m.sum();
  mass_matrix_cholesky(model, data, q, m);
  sum += m.sum();
  aba(model, data, q, qd, tau, out);
  sum += out.sum();
  forward_dynamics_crba(model, data, q, qd, tau, out);
  sum += out.sum();
  friction_torque(model, qd, out);
  sum += out.sum();
  friction_torque_derivative(model, qd, out);
  sum += out.sum();
  aba_derivatives(model, data, q, qd, tau, a, b, c);
  sum += a.sum() + b.sum() + c.sum();
  rnea_derivatives(model, data, q, qd, tau, a, b);
  sum += a.sum() + b.sum();
  rnea_derivatives_dual(model, data, q, qd, tau, a, b);
  sum += a.sum() + b.sum();
  S e = S(0);
  kinetic_energy(model, data, q, qd, e);
  sum += e;
  potential_energy(model, data, q, e);
  sum += e;
  return sum;
}
}  // namespace

double model_strict_instantiation_checksum() {
  return run_everything<double>() + static_cast<double>(run_everything<float>());
}
