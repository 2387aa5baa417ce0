#pragma once
// Inverse-kinematics feasibility of an intercept point with the arm model (retro::model), a finer
// reachability test than the workspace shell of intercept.hpp.
//
// Position-only damped least squares from a seed configuration:
//   e = target - tcp(q),  dq = Jp^T (Jp Jp^T + lambda^2 I)^-1 e  (step norm clamped to max_step_rad),
//   q <- clamp(q + dq, q_min + margin, q_max - margin),
// for at most max_iterations iterations (each: one forward kinematics + 3x7 Jacobian + 3x3 Cholesky).
// Feasible when |e| <= tolerance_m with every joint inside its limits shrunk by limit_margin_rad.
// Orientation is free (the hand may meet the ball from any direction), so this is a necessary test for
// a catch, not a sufficient one.
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>

#include "retro/belief/intercept.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::belief {

template <typename Scalar>
struct IkCheckSettings {
  int max_iterations = 60;
  Scalar tolerance_m = Scalar(0.005);
  Scalar damping_m = Scalar(0.05);        // lambda
  Scalar limit_margin_rad = Scalar(0.05);
  Scalar max_step_rad = Scalar(0.3);
};

enum class IkStatus : std::uint8_t { ok = 0, not_converged, invalid_input };

[[nodiscard]] constexpr const char* to_string(IkStatus s) noexcept {
  switch (s) {
    case IkStatus::ok: return "ok";
    case IkStatus::not_converged: return "not_converged";
    case IkStatus::invalid_input: return "invalid_input";
  }
  return "unknown";
}

// Failure modes: invalid_input (non-finite target/seed, bad settings): q_out = clamped seed (or zero if
// the seed is not finite), residual = +inf clamped to 1e9; not_converged: q_out = the last iterate
// (within limits), residual its TCP error. Bounded by max_iterations (at most 1000).
template <typename Scalar>
[[nodiscard]] inline IkStatus ik_position_feasible(const model::ArmModel<Scalar>& arm, model::ArmData<Scalar>& data,
                                                   const Vec3<Scalar>& target, const model::JointVec<Scalar>& q_seed,
                                                   const IkCheckSettings<Scalar>& s, model::JointVec<Scalar>& q_out,
                                                   Scalar& residual_m) noexcept {
  using std::sqrt;
  const model::JointVec<Scalar> lo = arm.q_min.array() + s.limit_margin_rad;
  const model::JointVec<Scalar> hi = arm.q_max.array() - s.limit_margin_rad;
  residual_m = Scalar(1e9);
  if (!all_finite(q_seed)) {
    q_out.setZero();
    return IkStatus::invalid_input;
  }
  model::JointVec<Scalar> q = q_seed.cwiseMax(lo).cwiseMin(hi);
  q_out = q;
  if (!all_finite(target) || !(s.max_iterations >= 1) || s.max_iterations > 1000 || !(s.tolerance_m > Scalar(0)) ||
      !(s.damping_m >= Scalar(0)) || !(s.max_step_rad > Scalar(0)) || !((hi - lo).minCoeff() > Scalar(0)))
    return IkStatus::invalid_input;
  Mat<Scalar, 3, model::kJoints> Jp;
  for (int it = 0; it <= s.max_iterations; ++it) {
    if (model::tcp_position_jacobian(arm, data, q, Jp) != model::ModelStatus::ok) return IkStatus::invalid_input;
    const Vec3<Scalar> e = target - data.tcp_position;
    residual_m = e.norm();
    q_out = q;
    if (residual_m <= s.tolerance_m) return IkStatus::ok;
    if (it == s.max_iterations) break;
    Mat3<Scalar> A;
    A.noalias() = Jp * Jp.transpose();
    A.diagonal().array() += s.damping_m * s.damping_m;
    const Eigen::LLT<Mat3<Scalar>> llt(A);
    if (llt.info() != Eigen::Success) break;
    model::JointVec<Scalar> dq;
    dq.noalias() = Jp.transpose() * llt.solve(e);
    const Scalar n = dq.norm();
    if (n > s.max_step_rad) dq *= s.max_step_rad / n;
    q = (q + dq).cwiseMax(lo).cwiseMin(hi);
  }
  return IkStatus::not_converged;
}

// Verify a choice (status ok) with the IK check: on failure the status becomes ik_infeasible (the rest
// of the choice is kept for diagnostics). Returns the (possibly updated) status; q_out as above.
template <typename Scalar>
[[nodiscard]] inline InterceptStatus verify_intercept_ik(const model::ArmModel<Scalar>& arm, model::ArmData<Scalar>& data,
                                                         const model::JointVec<Scalar>& q_seed,
                                                         const IkCheckSettings<Scalar>& s, InterceptChoice<Scalar>& choice,
                                                         model::JointVec<Scalar>& q_out) noexcept {
  if (choice.status != InterceptStatus::ok) {
    q_out = q_seed;
    if (!all_finite(q_out)) q_out.setZero();
    return choice.status;
  }
  Scalar residual = Scalar(0);
  if (ik_position_feasible(arm, data, choice.point.mean, q_seed, s, q_out, residual) != IkStatus::ok)
    choice.status = InterceptStatus::ik_infeasible;
  return choice.status;
}

}  // namespace retro::belief
