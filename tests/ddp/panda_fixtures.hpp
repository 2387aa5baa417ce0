#pragma once
// Shared set-up of the Panda DDP tests.
#include <memory>

#include "retro/ddp/panda_paper_problem.hpp"
#include "retro/ddp/panda_torque_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/panda.hpp"

namespace retro::ddp::testing {

using Torque = PandaTorqueProblem<double>;
using Paper = PandaPaperProblem<double>;

// Reference problem 1 (docs/ddp.md): torque form, p* = (0.6, 0, 0.5), x0 = (q_home, 0), u_ref = g(q_home).
inline std::unique_ptr<Torque> reference_torque_problem() {
  auto p = std::make_unique<Torque>();
  p->model = model::make_panda<double>();
  p->dt = 0.01;
  const model::JointVec<double> q0 = model::panda_home<double>();
  p->cost.q_ref = q0;
  p->cost.qd_ref.setZero();
  model::ArmData<double> data;
  (void)model::gravity_torque(p->model, data, q0, p->cost.u_ref);
  return p;
}

inline std::unique_ptr<Paper> reference_paper_problem() {
  auto p = std::make_unique<Paper>();
  p->model = model::make_panda<double>();
  p->dt = 0.02;
  p->cost.target = Vec3<double>(0.5, 0.2, 0.4);
  return p;
}

}  // namespace retro::ddp::testing
