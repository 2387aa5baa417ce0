#pragma once
// The workspace of the model algorithms: every intermediate buffer, preallocated. Default-constructible;
// one ArmData per thread (algorithms write into it). sizeof(ArmData<double>) is the memory footprint.
//
// What each algorithm leaves here (besides its explicit outputs):
//   forward_kinematics, tcp_jacobian, tcp_position_jacobian, tcp_jacobian_dot_times_qd:
//       frame_rotation / frame_position (all kFrames frames, base coordinates), tcp_position, tcp_rotation,
//       flange_position, flange_rotation.
//   crba: mass_matrix (also the explicit output).  mass_matrix_cholesky: mass_matrix_cholesky_factor.
//   the others: scratch only.
#include <array>
#include <type_traits>

#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/dual.hpp"
#include "retro/model/spatial.hpp"

namespace retro::model {

// Number of directions in the dual number used for the analytic-by-AD derivatives: 7 for q, 7 for qd.
inline constexpr int kDerivativeDirections = 2 * kJoints;

namespace detail {
template <typename S, typename MS>
struct RneaScratch {
  std::array<JointRotation<S, MS>, kJoints> rotation{};
  std::array<Vec3<S>, kJoints> force{};   // N, link frame, force exerted on link i by link i-1
  std::array<Vec3<S>, kJoints> moment{};  // N m, about the link origin
};

template <typename S>
struct AbaScratch {
  std::array<JointRotation<S, S>, kJoints> rotation{};
  // Articulated inertia [[A, B], [B', C]] ([angular; linear] about the link origin), by blocks.
  std::array<Sym3<S>, kJoints> inertia_a{};
  std::array<Mat3<S>, kJoints> inertia_b{};
  std::array<Sym3<S>, kJoints> inertia_c{};
  std::array<Vec<S, 6>, kJoints> bias_force{};
  std::array<Vec<S, 6>, kJoints> bias_acceleration{};  // c_i = v_i x (S qd_i)
  std::array<Vec<S, 6>, kJoints> u_vector{};           // U_i = IA_i S
  std::array<S, kJoints> d_inv{};                      // 1 / (S^T IA_i S)
  std::array<S, kJoints> u_scalar{};                   // tau_i - S^T pA_i
};

struct Empty {};

// World-frame quantities of the analytic RNEA derivatives (spatial vectors [angular; linear] at the
// base origin).
template <typename S>
struct AnalyticDerivativeScratch {
  std::array<Vec<S, 6>, kJoints> axis{};       // S_k: joint motion subspace
  std::array<Vec<S, 6>, kJoints> axis_dot{};   // Psi_dot_k = v_parent x S_k
  std::array<Vec<S, 6>, kJoints> axis_ddot{};  // Psi_ddot_k = a_parent x S_k + v_parent x Psi_dot_k
  std::array<Mat<S, 6, 6>, kJoints> inertia_c{};  // composite spatial inertia of the subtree
  std::array<Mat<S, 6, 6>, kJoints> b_c{};        // composite of B_i = -(I_i [v_i x] + (I_i [v_i x])^T)
  std::array<Vec<S, 6>, kJoints> momentum_c{};    // composite of h_i = I_i v_i
  std::array<Vec<S, 6>, kJoints> force_c{};       // composite of f_i = I_i a_i + v_i x* h_i
};

template <typename S>
struct DerivativeScratch {
  using D = Dual<S, kDerivativeDirections>;
  RneaScratch<D, S> rnea{};
  JointVec<D> q{};
  JointVec<D> qd{};
  JointVec<D> qdd{};
  JointVec<D> tau{};
  Mat<S, kJoints, kJoints> dtau_dq = Mat<S, kJoints, kJoints>::Zero();
  Mat<S, kJoints, kJoints> dtau_dqd = Mat<S, kJoints, kJoints>::Zero();
  Mat<S, kJoints, kJoints> minv = Mat<S, kJoints, kJoints>::Zero();
  AnalyticDerivativeScratch<S> analytic{};
};
}  // namespace detail

template <typename S>
struct ArmData {
  std::array<Mat3<S>, kFrames> frame_rotation = [] {
    std::array<Mat3<S>, kFrames> a{};
    for (auto& m : a) m = Mat3<S>::Identity();
    return a;
  }();
  std::array<Vec3<S>, kFrames> frame_position = [] {
    std::array<Vec3<S>, kFrames> a{};
    for (auto& v : a) v = Vec3<S>::Zero();
    return a;
  }();
  Vec3<S> tcp_position = Vec3<S>::Zero();       // m, base frame
  Mat3<S> tcp_rotation = Mat3<S>::Identity();   // TCP axes in the base frame
  Vec3<S> flange_position = Vec3<S>::Zero();    // m, base frame
  Mat3<S> flange_rotation = Mat3<S>::Identity();

  Mat<S, kJoints, kJoints> mass_matrix = Mat<S, kJoints, kJoints>::Identity();
  Mat<S, kJoints, kJoints> mass_matrix_cholesky_factor = Mat<S, kJoints, kJoints>::Identity();  // lower

  detail::RneaScratch<S, S> rnea{};
  detail::AbaScratch<S> aba{};
  // Composite rigid bodies of CRBA: mass, first moment, inertia about the link origin.
  std::array<S, kJoints> composite_mass{};
  std::array<Vec3<S>, kJoints> composite_h{};
  std::array<detail::Sym3<S>, kJoints> composite_inertia{};
  JointVec<S> tmp_a = JointVec<S>::Zero();
  JointVec<S> tmp_b = JointVec<S>::Zero();

  // The dual-number workspace exists only for floating-point scalars (not for a dual ArmData itself).
  std::conditional_t<std::is_floating_point_v<S>, detail::DerivativeScratch<S>, detail::Empty> derivative{};
};

}  // namespace retro::model
