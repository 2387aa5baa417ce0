#pragma once
// Torque-form Panda problem (reference problem 1 of docs/ddp.md):
//   x = (q, v) in R^14 (rad, rad/s), u = tau in R^7 (N m), box |tau| <= tau_max.
//   a = ABA(q, v, tau) (no friction),  v' = v + dt a,  q' = q + dt v' = q + v dt + a dt^2
//   (semi-implicit Euler; identical to the peer's "q' = q + v dt + a dt^2, v' = v + a dt").
//   running  l = dt * [0.5 w_tcp |p(q) - p*|^2 + 0.5 w_x |x - x_ref|^2 + 0.5 w_u |u - u_ref|^2
//                      + joint-limit and collision barriers]      (dt factor optional)
//   terminal 0.5 W_tcp |p - p*|^2 + 0.5 W_x |x - x_ref|^2 + 0.5 W_v |J(q) v - v*|^2 + barriers
// Hessians of the residual costs are Gauss-Newton (as Crocoddyl); gradients are exact.
#include "retro/core/fixed_types.hpp"
#include "retro/ddp/panda_costs.hpp"
#include "retro/ddp/panda_problem_common.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::ddp {

template <typename S>
struct PandaTorqueProblem : PandaProblemCommon<S, 14> {
  using Base = PandaProblemCommon<S, 14>;  // the shared part: types, parameters, common cost pieces
  using typename Base::Control, typename Base::State;
  using Base::cost, Base::dt, Base::model, Base::NU, Base::NX, Base::running_scale;
  struct Data : PandaProblemData<S> {
    Mat<S, 7, 7> da_dq = Mat<S, 7, 7>::Zero();    // ABA derivatives
    Mat<S, 7, 7> da_dv = Mat<S, 7, 7>::Zero();
    Mat<S, 7, 7> da_du = Mat<S, 7, 7>::Zero();
    Mat<S, 3, 7> dvel_dq = Mat<S, 3, 7>::Zero();  // d(J v)/dq
  };

  S torque_scale = S(1);     // control box = torque_scale * tau_max

  [[nodiscard]] bool valid() const noexcept { return this->valid_with_box_scale(torque_scale); }
  // x0 = (q0, qd0).
  [[nodiscard]] static State initial_state(const model::JointVec<S>& q0, const model::JointVec<S>& qd0) noexcept {
    State x;
    x << q0, qd0;
    return x;
  }

  void control_bounds(int, Control& lo, Control& hi) const noexcept {
    Base::symmetric_box(model.tau_max, torque_scale, lo, hi);
  }

  S running(Data& d, const State& x, const Control& u, int, State& xn) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const model::JointVec<S> v = x.template tail<7>();
    model::JointVec<S> a;
    // ABA and the kinematics at q share the joint rotations.
    (void)model::aba_with_kinematics(model, d.arm, q, v, u, a);
    const model::JointVec<S> vn = v + dt * a;
    xn << q + dt * vn, vn;
    S l = S(0.5) * cost.w_tcp_running * (d.arm.tcp_position - cost.target).squaredNorm();
    l += S(0.5) * cost.w_state_running * ((q - cost.q_ref).squaredNorm() + (v - cost.qd_ref).squaredNorm());
    l += S(0.5) * cost.w_control * (u - cost.u_ref).squaredNorm();
    this->template add_configuration_penalties<false>(d, q, true, l, nullptr, nullptr);
    return running_scale() * l;
  }

  S running_derivatives(Data& d, const State& x, const Control& u, int, RunningDerivatives<S, NX, NU>& o) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const model::JointVec<S> v = x.template tail<7>();
    const model::ModelStatus st = model::aba_derivatives(model, d.arm, q, v, u, d.da_dq, d.da_dv, d.da_du);
    const S dt2 = dt * dt;
    // v' = v + dt a ; q' = q + dt v'
    o.f_x.template block<7, 7>(7, 0) = dt * d.da_dq;
    o.f_x.template block<7, 7>(7, 7) = dt * d.da_dv;
    o.f_x.template block<7, 7>(7, 7).diagonal().array() += S(1);
    o.f_x.template block<7, 7>(0, 0) = dt2 * d.da_dq;
    o.f_x.template block<7, 7>(0, 0).diagonal().array() += S(1);
    o.f_x.template block<7, 7>(0, 7) = dt2 * d.da_dv;
    o.f_x.template block<7, 7>(0, 7).diagonal().array() += dt;
    o.f_u.template block<7, 7>(7, 0) = dt * d.da_du;
    o.f_u.template block<7, 7>(0, 0) = dt2 * d.da_du;
    // Cost.
    // aba_derivatives left the frames at q: the TCP Jacobian from them (the same bits as
    // tcp_position_jacobian, without a second kinematics pass).
    if (st == model::ModelStatus::ok) (void)model::point_jacobian(model, d.arm, model::kTcpFrame, Vec3<S>::Zero(), d.jp);
    else (void)model::tcp_position_jacobian(model, d.arm, q, d.jp);
    const Vec3<S> e = d.arm.tcp_position - cost.target;
    const model::JointVec<S> eq = q - cost.q_ref;
    const model::JointVec<S> ev = v - cost.qd_ref;
    const model::JointVec<S> eu = u - cost.u_ref;
    S l = S(0.5) * cost.w_tcp_running * e.squaredNorm() +
          S(0.5) * cost.w_state_running * (eq.squaredNorm() + ev.squaredNorm()) +
          S(0.5) * cost.w_control * eu.squaredNorm();
    model::JointVec<S> gq = cost.w_tcp_running * (d.jp.transpose() * e) + cost.w_state_running * eq;
    Mat<S, 7, 7> hq;
    hq.noalias() = cost.w_tcp_running * (d.jp.transpose() * d.jp);
    hq.diagonal().array() += cost.w_state_running;
    this->template add_configuration_penalties<true>(d, q, true, l, &gq, &hq);
    const S s = running_scale();
    o.l_x << s * gq, s * cost.w_state_running * ev;
    o.l_xx.setZero();
    o.l_xx.template block<7, 7>(0, 0) = s * hq;
    o.l_xx.template block<7, 7>(7, 7).diagonal().setConstant(s * cost.w_state_running);
    this->control_effort_derivatives(s, eu, o);
    return s * l;
  }

  S terminal(Data& d, const State& x) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const model::JointVec<S> v = x.template tail<7>();
    S l = S(0.5) * cost.w_state_terminal * ((q - cost.q_ref).squaredNorm() + (v - cost.qd_ref).squaredNorm());
    if (cost.w_tcp_velocity_terminal > S(0)) {
      (void)model::tcp_jacobian(model, d.arm, q, d.j6);
      const Vec3<S> ve = d.j6.template topRows<3>() * v - cost.tcp_velocity_target;
      l += S(0.5) * cost.w_tcp_velocity_terminal * ve.squaredNorm();
    } else {
      (void)model::forward_kinematics(model, d.arm, q);
    }
    l += S(0.5) * cost.w_tcp_terminal * (d.arm.tcp_position - cost.target).squaredNorm();
    this->template add_configuration_penalties<false>(d, q, true, l, nullptr, nullptr);
    return l;
  }

  S terminal_derivatives(Data& d, const State& x, State& lx, Mat<S, NX, NX>& lxx) const noexcept {
    const model::JointVec<S> q = x.template head<7>();
    const model::JointVec<S> v = x.template tail<7>();
    (void)model::tcp_jacobian(model, d.arm, q, d.j6);
    d.jp = d.j6.template topRows<3>();
    const Vec3<S> e = d.arm.tcp_position - cost.target;
    const model::JointVec<S> eq = q - cost.q_ref;
    const model::JointVec<S> ev = v - cost.qd_ref;
    S l = S(0.5) * cost.w_tcp_terminal * e.squaredNorm() +
          S(0.5) * cost.w_state_terminal * (eq.squaredNorm() + ev.squaredNorm());
    model::JointVec<S> gq = cost.w_tcp_terminal * (d.jp.transpose() * e) + cost.w_state_terminal * eq;
    model::JointVec<S> gv = cost.w_state_terminal * ev;
    Mat<S, 7, 7> hq;
    hq.noalias() = cost.w_tcp_terminal * (d.jp.transpose() * d.jp);
    hq.diagonal().array() += cost.w_state_terminal;
    lxx.setZero();
    if (cost.w_tcp_velocity_terminal > S(0)) {
      const Vec3<S> ve = d.jp * v - cost.tcp_velocity_target;
      l += S(0.5) * cost.w_tcp_velocity_terminal * ve.squaredNorm();
      tcp_jacobian_times_vector_derivative(d.j6, v, d.dvel_dq);  // d(J v)/dq
      const S w = cost.w_tcp_velocity_terminal;
      gq += w * (d.dvel_dq.transpose() * ve);
      gv += w * (d.jp.transpose() * ve);
      hq.noalias() += w * (d.dvel_dq.transpose() * d.dvel_dq);
      lxx.template block<7, 7>(7, 7).noalias() = w * (d.jp.transpose() * d.jp);
      lxx.template block<7, 7>(7, 0).noalias() = w * (d.jp.transpose() * d.dvel_dq);
      lxx.template block<7, 7>(0, 7) = lxx.template block<7, 7>(7, 0).transpose();
    }
    this->template add_configuration_penalties<true>(d, q, true, l, &gq, &hq);
    lx << gq, gv;
    lxx.template block<7, 7>(0, 0) += hq;
    lxx.template block<7, 7>(7, 7).diagonal().array() += cost.w_state_terminal;
    return l;
  }
};

}  // namespace retro::ddp
