#pragma once
// The controller's catch problem for the DDP solver (retro::ddp::Problem): the Panda as a joint-space
// double integrator, state x = (q, qd) (NX = 14: rad, rad/s), control u = qdd (NU = 7: rad/s^2),
//     q' = q + dt qd + dt^2/2 u,   qd' = qd + dt u          (exact zero-order-hold discretisation)
// running cost  dt [ r/2 |u|^2 + w_q/2 |q outside the soft box|^2 + w_qd/2 |qd outside the soft box|^2 ]
// terminal cost w_p/2 |tcp(q_T) - o|^2 + w_v/2 |J(q_T) qd_T - v_des|^2 + the same box penalties
// with o the intercept point (the belief mean at the intercept knot, m) and v_des the hand velocity
// wanted at the intercept (m/s: a fraction of the ball velocity, so the relative speed stays low).
//
// Why this form and not the paper's (q, tcp, target; u = qd): a velocity plan has unbounded
// acceleration at every node, which the command limits (qdd, jerk) then distort at 1 kHz; with u = qdd
// inside the box |u| <= qdd_max the plan is executable as it is. The target is a parameter of the cost
// (not part of the state), exactly the setting of the RETRO sensitivity form. It uses only the arm
// model's forward kinematics and position Jacobian.
//
// Derivatives: the dynamics are linear (constant f_x, f_u); the cost Hessians are Gauss-Newton; the
// terminal velocity residual's q-derivative d(J(q) qd)/dq is the closed form of the revolute chain
// (ddp::tcp_jacobian_times_vector_derivative, the torque problem's own). Closed form, not a finite
// difference: a difference quotient amplifies last-bit differences of sin/cos between libms, and the
// plans of the Cortex-M7 image and of the host must agree (docs/embedded.md).
#include <cstdint>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/ddp/panda_costs.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::control {

template <typename S>
struct CatchCostWeights {
  S position = S(2e4);          // w_p, 1/m^2 (cost units per m^2 of terminal position error)
  // w_v, s^2/m^2. 3.4 from `retro tune` (kl_threshold, velocity_weight; 10 throws, seed 1); on 200 held-out
  // throws (seed 1000) with lambda 0.594 it raised RETRO's catches from 139 to 154 (docs/controller.md).
  S velocity = S(3.4);
  S acceleration = S(2e-3);     // r, per (rad/s^2)^2 per second
  S joint_box = S(1e3);         // w_q, per rad^2 (outside [q_min + margin, q_max - margin])
  S joint_margin_rad = S(0.1);  // rad
  S velocity_box = S(1e2);      // w_qd, per (rad/s)^2 (outside +- velocity_fraction qd_max)
  S velocity_fraction = S(0.9);
  S acceleration_fraction = S(0.9);  // control box: +- this fraction of qdd_max
};

template <typename S>
class CatchProblem {
 public:
  using Scalar = S;
  static constexpr int NX = 14;
  static constexpr int NU = 7;
  using X = Vec<S, NX>;
  using U = Vec<S, NU>;
  struct Data {
    model::ArmData<S> arm{};
  };

  const model::ArmModel<S>* model = nullptr;  // must outlive the problem
  CatchCostWeights<S> weights{};
  S dt_s = S(0.01);
  Vec3<S> target_m = Vec3<S>::Zero();
  Vec3<S> hand_velocity_m_s = Vec3<S>::Zero();
  Vec<S, 7> q_lo = Vec<S, 7>::Constant(S(-2.8));   // rad, soft box (limits + margin)
  Vec<S, 7> q_hi = Vec<S, 7>::Constant(S(2.8));
  Vec<S, 7> qd_soft = Vec<S, 7>::Constant(S(2));   // rad/s
  Vec<S, 7> u_max = Vec<S, 7>::Constant(S(7));     // rad/s^2

  // Copy the limits of the arm model (with the weights' margins and fractions).
  void set_limits_from_model() noexcept {
    if (model == nullptr) return;
    for (int i = 0; i < 7; ++i) {
      q_lo(i) = model->q_min(i) + weights.joint_margin_rad;
      q_hi(i) = model->q_max(i) - weights.joint_margin_rad;
      qd_soft(i) = weights.velocity_fraction * model->qd_max(i);
      u_max(i) = weights.acceleration_fraction * model->qdd_max(i);
    }
  }

  [[nodiscard]] bool valid() const noexcept {
    return model != nullptr && is_finite(dt_s) && dt_s > S(0) && all_finite(target_m) &&
           all_finite(hand_velocity_m_s) && all_finite(q_lo) && all_finite(q_hi) && all_finite(u_max);
  }

  S running(Data&, const X& x, const U& u, int, X& x_next) const noexcept {
    step(x, u, x_next);
    return dt_s * (S(0.5) * weights.acceleration * u.squaredNorm() + box_cost(x));
  }

  S running_derivatives(Data&, const X& x, const U& u, int, ddp::RunningDerivatives<S, NX, NU>& d) const noexcept {
    d.f_x.setIdentity();
    d.f_x.template block<7, 7>(0, 7).diagonal().setConstant(dt_s);
    d.f_u.setZero();
    d.f_u.template block<7, 7>(0, 0).diagonal().setConstant(S(0.5) * dt_s * dt_s);
    d.f_u.template block<7, 7>(7, 0).diagonal().setConstant(dt_s);
    d.l_x.setZero();
    d.l_xx.setZero();
    box_derivatives(x, dt_s, d.l_x, d.l_xx);
    d.l_u = (dt_s * weights.acceleration) * u;
    d.l_uu.setZero();
    d.l_uu.diagonal().setConstant(dt_s * weights.acceleration);
    d.l_ux.setZero();
    return dt_s * (S(0.5) * weights.acceleration * u.squaredNorm() + box_cost(x));
  }

  S terminal(Data& data, const X& x) const noexcept {
    const Vec<S, 7> q = x.template head<7>();
    const Vec<S, 7> qd = x.template tail<7>();
    Mat<S, 3, 7> J;
    model::tcp_position_jacobian(*model, data.arm, q, J);
    const Vec3<S> e = data.arm.tcp_position - target_m;
    const Vec3<S> ev = J * qd - hand_velocity_m_s;
    return S(0.5) * weights.position * e.squaredNorm() + S(0.5) * weights.velocity * ev.squaredNorm() + box_cost(x);
  }

  S terminal_derivatives(Data& data, const X& x, X& l_x, Mat<S, NX, NX>& l_xx) const noexcept {
    const Vec<S, 7> q = x.template head<7>();
    const Vec<S, 7> qd = x.template tail<7>();
    Mat<S, 6, 7> J6;
    model::tcp_jacobian(*model, data.arm, q, J6);
    const Mat<S, 3, 7> J = J6.template topRows<3>();
    const Vec3<S> e = data.arm.tcp_position - target_m;
    const Vec3<S> ev = J * qd - hand_velocity_m_s;
    Mat<S, 3, 7> Jv_q;  // d(J(q) qd)/dq
    ddp::tcp_jacobian_times_vector_derivative(J6, qd, Jv_q);
    l_x.setZero();
    l_xx.setZero();
    l_x.template head<7>() = weights.position * (J.transpose() * e) + weights.velocity * (Jv_q.transpose() * ev);
    l_x.template tail<7>() = weights.velocity * (J.transpose() * ev);
    l_xx.template block<7, 7>(0, 0) =
        weights.position * (J.transpose() * J) + weights.velocity * (Jv_q.transpose() * Jv_q);
    l_xx.template block<7, 7>(0, 7) = weights.velocity * (Jv_q.transpose() * J);
    l_xx.template block<7, 7>(7, 0) = weights.velocity * (J.transpose() * Jv_q);
    l_xx.template block<7, 7>(7, 7) = weights.velocity * (J.transpose() * J);
    box_derivatives(x, S(1), l_x, l_xx);
    return S(0.5) * weights.position * e.squaredNorm() + S(0.5) * weights.velocity * ev.squaredNorm() + box_cost(x);
  }

  void control_bounds(int, U& lower, U& upper) const noexcept {
    upper = u_max;
    lower = -u_max;
  }

  void step(const X& x, const U& u, X& x_next) const noexcept {
    x_next.template head<7>() =
        x.template head<7>() + dt_s * x.template tail<7>() + (S(0.5) * dt_s * dt_s) * u;
    x_next.template tail<7>() = x.template tail<7>() + dt_s * u;
  }

 private:
  [[nodiscard]] S box_cost(const X& x) const noexcept {
    S c = S(0);
    for (int i = 0; i < 7; ++i) {
      const S q = x(i);
      const S vq = q < q_lo(i) ? q - q_lo(i) : (q > q_hi(i) ? q - q_hi(i) : S(0));
      const S qd = x(7 + i);
      const S vd = qd < -qd_soft(i) ? qd + qd_soft(i) : (qd > qd_soft(i) ? qd - qd_soft(i) : S(0));
      c += S(0.5) * (weights.joint_box * vq * vq + weights.velocity_box * vd * vd);
    }
    return c;
  }
  void box_derivatives(const X& x, S scale, X& l_x, Mat<S, NX, NX>& l_xx) const noexcept {
    for (int i = 0; i < 7; ++i) {
      const S q = x(i);
      const S vq = q < q_lo(i) ? q - q_lo(i) : (q > q_hi(i) ? q - q_hi(i) : S(0));
      if (vq != S(0)) {
        l_x(i) += scale * weights.joint_box * vq;
        l_xx(i, i) += scale * weights.joint_box;
      }
      const S qd = x(7 + i);
      const S vd = qd < -qd_soft(i) ? qd + qd_soft(i) : (qd > qd_soft(i) ? qd - qd_soft(i) : S(0));
      if (vd != S(0)) {
        l_x(7 + i) += scale * weights.velocity_box * vd;
        l_xx(7 + i, 7 + i) += scale * weights.velocity_box;
      }
    }
  }
};

}  // namespace retro::control
