#pragma once
// Paper-form Panda problem (the RETRO paper's experimental platform):
//   x = (q, p_tcp, target) in R^13 (rad, m, m), u = joint velocities in R^7 (rad/s), |u| <= qd_max.
//   q' = q + dt u,  p' = FK(q'),  target' = target.
//   running  l = dt * [0.5 w_u |u - u_ref|^2 + 0.5 w_tcp |p - target|^2 + 0.5 w_x |q - q_ref|^2
//                      + joint-limit and collision barriers]       (dt factor optional)
//   terminal 0.5 W_tcp |p - target|^2 + 0.5 W_x |q - q_ref|^2 + barriers   (the intercept cost)
// The TCP-velocity-at-intercept term is not available here (velocity is not in the state); use the
// torque form for it. Provides the second-order dynamics term (Hessian of FK) for full DDP.
#include "retro/core/fixed_types.hpp"
#include "retro/ddp/panda_costs.hpp"
#include "retro/ddp/panda_problem_common.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::ddp {

template <typename S>
struct PandaPaperProblem : PandaProblemCommon<S, 13> {
  using Base = PandaProblemCommon<S, 13>;  // the shared part: types, parameters, common cost pieces
  using typename Base::Control, typename Base::State;
  using Base::cost, Base::dt, Base::model, Base::NU, Base::NX, Base::running_scale;
  struct Data : PandaProblemData<S> {
    Mat<S, 7, 7> h = Mat<S, 7, 7>::Zero();  // contracted FK Hessian (full DDP)
  };

  S velocity_scale = S(1);    // control box = velocity_scale * qd_max

  PandaPaperProblem() noexcept {
    cost.w_control = S(1e-2);
    cost.w_tcp_running = S(0);
    cost.w_state_running = S(0);
    cost.w_state_terminal = S(0);
  }

  [[nodiscard]] bool valid() const noexcept { return this->valid_with_box_scale(velocity_scale); }
  // x0 = (q0, FK(q0), target). `data` is scratch.
  [[nodiscard]] State initial_state(Data& d, const model::JointVec<S>& q0) const noexcept {
    (void)model::forward_kinematics(model, d.arm, q0);
    State x;
    x << q0, d.arm.tcp_position, cost.target;
    return x;
  }

  void control_bounds(int, Control& lo, Control& hi) const noexcept {
    Base::symmetric_box(model.qd_max, velocity_scale, lo, hi);
  }

  S running(Data& d, const State& x, const Control& u, int, State& xn) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const model::JointVec<S> qn = q + dt * u;
    (void)model::forward_kinematics(model, d.arm, qn);
    xn << qn, d.arm.tcp_position, x.template tail<3>();
    const Vec3<S> e = x.template segment<3>(7) - x.template tail<3>();
    S l = S(0.5) * cost.w_control * (u - cost.u_ref).squaredNorm() + S(0.5) * cost.w_tcp_running * e.squaredNorm() +
          S(0.5) * cost.w_state_running * (q - cost.q_ref).squaredNorm();
    this->template add_configuration_penalties<false>(d, q, false, l, nullptr, nullptr);
    return running_scale() * l;
  }

  S running_derivatives(Data& d, const State& x, const Control& u, int, RunningDerivatives<S, NX, NU>& o) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const model::JointVec<S> qn = q + dt * u;
    (void)model::tcp_position_jacobian(model, d.arm, qn, d.jp);
    o.f_x.setZero();
    o.f_x.template block<7, 7>(0, 0).setIdentity();
    o.f_x.template block<3, 7>(7, 0) = d.jp;
    o.f_x.template block<3, 3>(10, 10).setIdentity();
    o.f_u.setZero();
    o.f_u.template block<7, 7>(0, 0).diagonal().setConstant(dt);
    o.f_u.template block<3, 7>(7, 0) = dt * d.jp;
    const Vec3<S> e = x.template segment<3>(7) - x.template tail<3>();
    const model::JointVec<S> eq = q - cost.q_ref;
    const model::JointVec<S> eu = u - cost.u_ref;
    S l = S(0.5) * cost.w_control * eu.squaredNorm() + S(0.5) * cost.w_tcp_running * e.squaredNorm() +
          S(0.5) * cost.w_state_running * eq.squaredNorm();
    model::JointVec<S> gq = cost.w_state_running * eq;
    Mat<S, 7, 7> hq = Mat<S, 7, 7>::Zero();
    hq.diagonal().setConstant(cost.w_state_running);
    this->template add_configuration_penalties<true>(d, q, false, l, &gq, &hq);
    const S s = running_scale();
    o.l_x.setZero();
    o.l_x.template head<7>() = s * gq;
    o.l_x.template segment<3>(7) = s * cost.w_tcp_running * e;
    o.l_x.template tail<3>() = -s * cost.w_tcp_running * e;
    o.l_xx.setZero();
    o.l_xx.template block<7, 7>(0, 0) = s * hq;
    tcp_target_block(s * cost.w_tcp_running, o.l_xx);
    this->control_effort_derivatives(s, eu, o);
    return s * l;
  }

  S terminal(Data& d, const State& x) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const Vec3<S> e = x.template segment<3>(7) - x.template tail<3>();
    S l = S(0.5) * cost.w_tcp_terminal * e.squaredNorm() + S(0.5) * cost.w_state_terminal * (q - cost.q_ref).squaredNorm();
    this->template add_configuration_penalties<false>(d, q, false, l, nullptr, nullptr);
    return l;
  }

  S terminal_derivatives(Data& d, const State& x, State& lx, Mat<S, NX, NX>& lxx) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const Vec3<S> e = x.template segment<3>(7) - x.template tail<3>();
    const model::JointVec<S> eq = q - cost.q_ref;
    S l = S(0.5) * cost.w_tcp_terminal * e.squaredNorm() + S(0.5) * cost.w_state_terminal * eq.squaredNorm();
    model::JointVec<S> gq = cost.w_state_terminal * eq;
    Mat<S, 7, 7> hq = Mat<S, 7, 7>::Zero();
    hq.diagonal().setConstant(cost.w_state_terminal);
    this->template add_configuration_penalties<true>(d, q, false, l, &gq, &hq);
    lx.setZero();
    lx.template head<7>() = gq;
    lx.template segment<3>(7) = cost.w_tcp_terminal * e;
    lx.template tail<3>() = -cost.w_tcp_terminal * e;
    lxx.setZero();
    lxx.template block<7, 7>(0, 0) = hq;
    tcp_target_block(cost.w_tcp_terminal, lxx);
    return l;
  }

  // Full DDP: lambda . d2 f, only p' = FK(q + dt u) is nonlinear. Adds to the outputs.
  void dynamics_hessian(Data& d, const State& x, const Control& u, int, const State& lambda, Mat<S, NX, NX>& hxx,
                        Mat<S, NU, NX>& hux, Mat<S, NU, NU>& huu) const noexcept {
    const model::JointVec<S> qn = x.template head<7>() + dt * u;
    (void)model::tcp_jacobian(model, d.arm, qn, d.j6);
    tcp_position_hessian_contracted<S>(d.j6, Vec3<S>(lambda.template segment<3>(7)), d.h);
    hxx.template block<7, 7>(0, 0) += d.h;
    hux.template block<7, 7>(0, 0) += dt * d.h;
    huu += (dt * dt) * d.h;
  }

 private:
  // Hessian of 0.5 w |p - target|^2 in (p, target).
  static void tcp_target_block(S w, Mat<S, NX, NX>& h) noexcept {
    for (int i = 0; i < 3; ++i) {
      h(7 + i, 7 + i) += w;
      h(10 + i, 10 + i) += w;
      h(7 + i, 10 + i) -= w;
      h(10 + i, 7 + i) -= w;
    }
  }
};

}  // namespace retro::ddp
