#pragma once
// The inner 1 kHz joint-space tracking law that follows a joint reference (q_ref, qd_ref, qdd_ref).
//
// Torque interface (computed torque with gravity and friction compensation):
//     qdd_des = qdd_ref + Kp (q_ref - q) + Kd (qd_ref - qd)
//     tau     = rnea(q, qd, qdd_des) + friction(qd)        = M qdd_des + C qd + g + tau_f
// which is the HAL's total-torque convention (hal/arm.hpp). With the model exact, the closed loop is the
// linear error dynamics e'' + Kd e' + Kp e = 0 per joint (critically damped for Kd = 2 sqrt(Kp)).
// Position interface: the drive closes its own loop; the law only forwards q_ref (the command limits
// then make it admissible).
//
// The model is a template parameter: any model/data pair for which `rnea(model, data, q, qd, qdd, tau)`
// and `friction_torque(model, qd, tau_f)` are found by argument-dependent lookup (retro::model's
// ArmModel/ArmData, whose headers are included here so that the lookup always sees them).
#include <cstdint>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"

namespace retro::control {

template <typename Scalar>
struct TrackingGains {
  Vec<Scalar, 7> kp = Vec<Scalar, 7>::Constant(Scalar(400));  // 1/s^2 (natural frequency 20 rad/s)
  Vec<Scalar, 7> kd = Vec<Scalar, 7>::Constant(Scalar(40));   // 1/s   (critically damped: 2 sqrt(kp))
  bool friction_compensation = true;
};

enum class TrackingStatus : std::uint8_t {
  ok = 0,
  non_finite_input,  // a reference or measurement was NaN/inf: tau = gravity-free zero (see below)
};

[[nodiscard]] constexpr const char* to_string(TrackingStatus s) noexcept {
  switch (s) {
    case TrackingStatus::ok: return "ok";
    case TrackingStatus::non_finite_input: return "non_finite_input";
  }
  return "unknown";
}

// Computed torque. Failure: any non-finite input (or a non-finite model result) returns
// non_finite_input and sets tau to zero; the caller then holds or safe-stops (the command limits ramp
// the torque at the rate limit, never a step).
template <typename Scalar, typename Model, typename Data>
inline TrackingStatus computed_torque(const Model& model, Data& data, const TrackingGains<Scalar>& gains,
                                      const Vec<Scalar, 7>& q_ref, const Vec<Scalar, 7>& qd_ref,
                                      const Vec<Scalar, 7>& qdd_ref, const Vec<Scalar, 7>& q,
                                      const Vec<Scalar, 7>& qd, Vec<Scalar, 7>& tau) noexcept {
  if (!all_finite(q_ref) || !all_finite(qd_ref) || !all_finite(qdd_ref) || !all_finite(q) || !all_finite(qd)) {
    tau.setZero();
    return TrackingStatus::non_finite_input;
  }
  Vec<Scalar, 7> qdd_des = qdd_ref;
  qdd_des.array() += gains.kp.array() * (q_ref - q).array() + gains.kd.array() * (qd_ref - qd).array();
  rnea(model, data, q, qd, qdd_des, tau);
  if (gains.friction_compensation) {
    Vec<Scalar, 7> tau_f;
    friction_torque(model, qd, tau_f);
    tau += tau_f;
  }
  if (!all_finite(tau)) {
    tau.setZero();
    return TrackingStatus::non_finite_input;
  }
  return TrackingStatus::ok;
}

}  // namespace retro::control
