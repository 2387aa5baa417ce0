#pragma once
// How the shipped Panda DDP problems see the target, for the adjustment's Nominal (after
// nominal_from_ddp). Both costs hold 1/2 W_t |p_tcp - target|^2 with
//   W_t = running_scale * w_tcp_running I (t < T),  W_T = w_tcp_terminal I.
// Paper form (x = (q, p, target), the target is a constant state): h(x) = p - x_target + target, so
//   task_point = p_bar - target_bar + cost.target (= p_bar on the DDP's own rollout), H = [0 I -I];
//   a shift d of the parameter is the same as a shift of the target state (docs/retro_math.md 1).
// Torque form (x = (q, v), the target is a parameter): h(x) = FK(q), H = [J_p(q) 0].
#include <cstddef>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/ddp/panda_paper_problem.hpp"
#include "retro/ddp/panda_torque_problem.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::adjust {

namespace detail {
template <typename S, int NX, int NU, int T>
inline void panda_weights(S running_weight, S terminal_weight, Nominal<S, NX, NU, T>& n) noexcept {
  for (int t = 0; t <= T; ++t)
    n.target_weight[static_cast<std::size_t>(t)] = (t == T ? terminal_weight : running_weight) * Mat3<S>::Identity();
}

// The start of every coupling: the coupling arrays zeroed (so that a failure leaves no target term), then
// the problem's parameters and the nominal checked.
template <typename Problem, typename S, int NX, int NU, int T>
inline AdjustStatus clear_and_check(const Problem& p, Nominal<S, NX, NU, T>& n) noexcept {
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    n.task_point[i].setZero();
    n.task_jacobian[i].setZero();
    n.target_weight[i].setZero();
  }
  if (!p.valid()) return AdjustStatus::invalid_input;
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    if (!all_finite(n.x_bar[i])) return AdjustStatus::invalid_input;
  }
  return AdjustStatus::ok;
}
}  // namespace detail

// Failure mode: invalid_input (the problem's parameters are not valid or the nominal is not finite);
// then the coupling arrays are zero (no target term: any adjustment is zero).
template <typename S, int T>
AdjustStatus set_target_coupling(const ddp::PandaPaperProblem<S>& p, Nominal<S, 13, 7, T>& n) noexcept {
  const AdjustStatus checked = detail::clear_and_check(p, n);
  if (checked != AdjustStatus::ok) return checked;
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    n.task_point[i] = n.x_bar[i].template segment<3>(7) - n.x_bar[i].template tail<3>() + p.cost.target;
    n.task_jacobian[i].template block<3, 3>(0, 7).setIdentity();
    n.task_jacobian[i].template block<3, 3>(0, 10) = -Mat3<S>::Identity();
  }
  detail::panda_weights(p.running_scale() * p.cost.w_tcp_running, p.cost.w_tcp_terminal, n);
  return AdjustStatus::ok;
}

template <typename S, int T>
AdjustStatus set_target_coupling(const ddp::PandaTorqueProblem<S>& p, typename ddp::PandaTorqueProblem<S>::Data& d,
                                 Nominal<S, 14, 7, T>& n) noexcept {
  const AdjustStatus checked = detail::clear_and_check(p, n);
  if (checked != AdjustStatus::ok) return checked;
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    const model::JointVec<S> q = n.x_bar[i].template head<7>();
    (void)model::forward_kinematics(p.model, d.arm, q);
    n.task_point[i] = d.arm.tcp_position;
    (void)model::tcp_position_jacobian(p.model, d.arm, q, d.jp);
    n.task_jacobian[i].template block<3, 7>(0, 0) = d.jp;
  }
  detail::panda_weights(p.running_scale() * p.cost.w_tcp_running, p.cost.w_tcp_terminal, n);
  return AdjustStatus::ok;
}

}  // namespace retro::adjust
