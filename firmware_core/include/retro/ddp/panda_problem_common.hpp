#pragma once
// The part the two shipped Panda problems (panda_paper_problem.hpp, panda_torque_problem.hpp) share:
// dimensions and types, the parameters (arm model, cost weights, dt), validity, the running-cost scale,
// the symmetric control box, and the cost pieces that do not depend on the form (joint-limit and
// collision barriers at a configuration, the control-effort derivatives).
// Each problem derives from PandaProblemCommon<S, NX> and adds its dynamics, its box scale, its Data and
// the costs that read its state layout; each problem's Data derives from PandaProblemData<S>.
#include <cmath>
#include <type_traits>

#include "retro/core/fixed_types.hpp"
#include "retro/ddp/panda_costs.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::ddp {

// Scratch both problems use (each problem's Data derives from it and adds its own).
template <typename S>
struct PandaProblemData {
  model::ArmData<S> arm{};
  PandaCostScratch<S> cost{};
  Mat<S, 3, kJoints> jp = Mat<S, 3, kJoints>::Zero();  // TCP position Jacobian
  Mat<S, 6, kJoints> j6 = Mat<S, 6, kJoints>::Zero();  // TCP Jacobian (linear rows 0..2, axes 3..5)
};

template <typename S, int NX_>
struct PandaProblemCommon {
  static_assert(std::is_floating_point_v<S>, "PandaProblemCommon: S must be a floating-point type");
  static_assert(is_fixed_dimension<NX_> && NX_ >= kJoints, "PandaProblemCommon: the state starts with q (7)");
  using Scalar = S;
  static constexpr int NX = NX_;
  static constexpr int NU = kJoints;
  using State = Vec<S, NX>;
  using Control = Vec<S, NU>;

  model::ArmModel<S> model{};
  PandaCostParams<S> cost{};
  S dt = S(0.01);  // s, runtime (stretch the horizon to the intercept time)

  // dt when the running cost is multiplied by dt (cost.running_cost_times_dt), else 1.
  [[nodiscard]] S running_scale() const noexcept { return cost.running_cost_times_dt ? dt : S(1); }

 protected:
  // valid() of a problem whose control box is box_scale times a model limit.
  [[nodiscard]] bool valid_with_box_scale(S box_scale) const noexcept {
    return cost.valid() && std::isfinite(dt) && dt > S(0) && std::isfinite(box_scale) && box_scale >= S(0);
  }

  // The box |u| <= scale * limit.
  static void symmetric_box(const model::JointVec<S>& limit, S scale, Control& lo, Control& hi) noexcept {
    hi = scale * limit;
    lo = -hi;
  }

  // Adds the joint-limit and collision barriers at q to l (in this order), and with kDerivs their
  // gradient / Gauss-Newton Hessian in q to *g / *h. `kinematics_at_q`: the caller has already run the
  // forward kinematics at q on d.arm; otherwise it is run here, only when the collision term is on.
  // Data: the problem's scratch (derived from PandaProblemData<S>).
  template <bool kDerivs, typename Data>
  void add_configuration_penalties(Data& d, const model::JointVec<S>& q, bool kinematics_at_q, S& l,
                                   model::JointVec<S>* g, Mat<S, kJoints, kJoints>* h) const noexcept {
    l += joint_limit_cost<S, kDerivs>(model, cost, q, g, h);
    if (!kinematics_at_q) {
      if (!(cost.w_collision > S(0))) return;
      (void)model::forward_kinematics(model, d.arm, q);
    }
    l += collision_cost<S, kDerivs>(model, cost, d.arm, d.cost, g, h);
  }

  // l_u, l_uu, l_ux of s * 0.5 w_u |u - u_ref|^2 (eu = u - u_ref); no cross term in either form.
  void control_effort_derivatives(S s, const Control& eu, RunningDerivatives<S, NX, NU>& o) const noexcept {
    o.l_u = s * cost.w_control * eu;
    o.l_uu.setZero();
    o.l_uu.diagonal().setConstant(s * cost.w_control);
    o.l_ux.setZero();
  }
};

}  // namespace retro::ddp
