#pragma once
// The Gaz et al. (RA-L 2019) joint friction model of the Panda:
//   tau_f,i(qd_i) = p1 / (1 + exp(-p2 (qd_i + p3))) - p1 / (1 + exp(-p2 p3))      (N m)
// a smooth, saturating function with tau_f(0) = 0. Sign convention: tau_f is the torque the motors spend
// on friction, so the full model is tau = M qdd + C qd + g + tau_f, i.e. qdd = aba(q, qd, tau - tau_f).
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_model.hpp"

namespace retro::model {

// Failure: non-finite qd -> non_finite_input, tau_f = 0. Large |qd| saturates (exp overflows to inf,
// the logistic term goes to 0 or p1): always finite for finite qd.
template <typename S>
inline ModelStatus friction_torque(const ArmModel<S>& model, const In<JointVec<S>>& qd, JointVec<S>& tau_f) noexcept {
  if (!all_finite(qd)) {
    tau_f.setZero();
    return ModelStatus::non_finite_input;
  }
  using std::exp;
  const auto& f = model.friction;
  for (int i = 0; i < kJoints; ++i)
    tau_f(i) = f.p1(i) / (S(1) + exp(-f.p2(i) * (qd(i) + f.p3(i)))) - f.offset(i);
  return ModelStatus::ok;
}

// d tau_f / d qd: the friction model is per joint, so this is the diagonal (N m s / rad):
//   p1 p2 e / (1 + e)^2,  e = exp(-p2 (qd + p3)).
// Failure: non-finite qd -> non_finite_input, dtau_f = 0.
template <typename S>
inline ModelStatus friction_torque_derivative(const ArmModel<S>& model, const In<JointVec<S>>& qd,
                                              JointVec<S>& dtau_f_dqd) noexcept {
  if (!all_finite(qd)) {
    dtau_f_dqd.setZero();
    return ModelStatus::non_finite_input;
  }
  using std::exp;
  const auto& f = model.friction;
  for (int i = 0; i < kJoints; ++i) {
    // The logistic derivative is even in x: use e = exp(-|x|) <= 1 so it neither overflows nor loses
    // precision to 1 - s cancellation at high speed.
    using std::abs;
    const S e = exp(-abs(f.p2(i) * (qd(i) + f.p3(i))));
    const S one_e = S(1) + e;
    dtau_f_dqd(i) = f.p1(i) * f.p2(i) * e / (one_e * one_e);
  }
  return ModelStatus::ok;
}

}  // namespace retro::model
