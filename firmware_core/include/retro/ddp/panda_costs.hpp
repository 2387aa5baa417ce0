#pragma once
// Cost terms shared by the two shipped Panda problems (paper form and torque form): parameters and the
// configuration-dependent penalties (smooth joint limits, collision spheres against the floor, a table
// box and spherical obstacles), with exact gradients and Gauss-Newton Hessians.
//
// Penalties are quadratic barriers 0.5 w max(0, m - d)^2 (continuously differentiable, as Crocoddyl's
// quadratic-barrier activation): d is the distance to the limit (rad) or the clearance (m) and m the
// margin where the penalty starts.
#include <array>
#include <cmath>
#include <limits>

#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/kinematics.hpp"

namespace retro::ddp {

inline constexpr int kMaxObstacles = 4;
using model::kJoints;

template <typename S>
struct SphereObstacle {
  Vec3<S> center = Vec3<S>::Zero();  // m, base frame
  S radius = S(0);                   // m
};

template <typename S>
struct PandaCostParams {
  Vec3<S> target = Vec3<S>(S(0.6), S(0), S(0.5));  // m, base frame (the intercept point)
  S w_tcp_running = S(1);        // running TCP-to-target weight (1/m^2)
  S w_tcp_terminal = S(100);     // terminal TCP-to-target weight
  S w_tcp_velocity_terminal = S(0);  // terminal TCP velocity weight (torque form only)
  Vec3<S> tcp_velocity_target = Vec3<S>::Zero();  // m/s
  S w_control = S(1e-4);         // 0.5 w |u - u_ref|^2
  model::JointVec<S> u_ref = model::JointVec<S>::Zero();
  S w_state_running = S(1e-2);   // 0.5 w |x - x_ref|^2 on the joint part of the state
  S w_state_terminal = S(1e-2);
  model::JointVec<S> q_ref = model::JointVec<S>::Zero();   // rad
  model::JointVec<S> qd_ref = model::JointVec<S>::Zero();  // rad/s (torque form)
  S w_joint_limit = S(0);        // joint-limit barrier weight
  S joint_limit_margin = S(0.1); // rad inside [q_min, q_max] where the barrier starts
  S w_collision = S(0);          // collision barrier weight
  S collision_margin = S(0.05);  // m of clearance where the barrier starts
  S floor_z = S(0);              // m, floor height
  bool table_enabled = false;
  Vec3<S> table_min = Vec3<S>(S(0.35), S(-0.6), S(0));   // m, axis-aligned box
  Vec3<S> table_max = Vec3<S>(S(1.2), S(0.6), S(0.1));
  std::array<SphereObstacle<S>, kMaxObstacles> obstacles{};
  int obstacle_count = 0;
  bool running_cost_times_dt = true;  // the running cost is multiplied by dt (the terminal cost is not)

  [[nodiscard]] bool valid() const noexcept {
    bool ok = all_finite(target) && all_finite(tcp_velocity_target) && all_finite(u_ref) && all_finite(q_ref) &&
              all_finite(qd_ref) && all_finite(table_min) && all_finite(table_max) && obstacle_count >= 0 &&
              obstacle_count <= kMaxObstacles;
    const S w[] = {w_tcp_running, w_tcp_terminal, w_tcp_velocity_terminal, w_control, w_state_running,
                   w_state_terminal, w_joint_limit, joint_limit_margin, w_collision, collision_margin};
    for (S v : w) ok = ok && std::isfinite(v) && v >= S(0);
    ok = ok && std::isfinite(floor_z);
    for (const auto& o : obstacles) ok = ok && all_finite(o.center) && std::isfinite(o.radius) && o.radius >= S(0);
    return ok;
  }
};

// Scratch of the cost terms (inside the problem's Data).
template <typename S>
struct PandaCostScratch {
  std::array<Vec3<S>, model::kLinkSpheres> centers{};
  Mat<S, 3, kJoints> jp = Mat<S, 3, kJoints>::Zero();
};

// Joint-limit barrier: adds the cost (returned), and with derivatives its gradient / Hessian in q.
template <typename S, bool kDerivs>
inline S joint_limit_cost(const model::ArmModel<S>& m, const PandaCostParams<S>& c, const model::JointVec<S>& q,
                          model::JointVec<S>* g, Mat<S, kJoints, kJoints>* h) noexcept {
  if (!(c.w_joint_limit > S(0))) return S(0);
  S cost = S(0);
  for (int i = 0; i < kJoints; ++i) {
    const S lo = m.q_min(i) + c.joint_limit_margin;
    const S hi = m.q_max(i) - c.joint_limit_margin;
    S v = S(0);
    if (q(i) < lo) v = q(i) - lo;
    else if (q(i) > hi) v = q(i) - hi;
    if (v != S(0)) {
      cost += S(0.5) * c.w_joint_limit * v * v;
      if constexpr (kDerivs) {
        (*g)(i) += c.w_joint_limit * v;
        (*h)(i, i) += c.w_joint_limit;
      }
    }
  }
  return cost;
}

namespace detail {
// Clearance of a sphere (centre p, radius r) to the environment item `item` (0 floor, 1 table,
// 2.. obstacles) and the unit gradient of the clearance with respect to p.
template <typename S>
inline S clearance(const PandaCostParams<S>& c, int item, const Vec3<S>& p, S r, Vec3<S>& n) noexcept {
  if (item == 0) {
    n = Vec3<S>(S(0), S(0), S(1));
    return p.z() - r - c.floor_z;
  }
  if (item == 1) {
    const Vec3<S> cp = p.cwiseMax(c.table_min).cwiseMin(c.table_max);
    const Vec3<S> diff = p - cp;
    const S d = diff.norm();
    n = d > S(1e-12) ? Vec3<S>(diff / d) : Vec3<S>(S(0), S(0), S(1));
    return d - r;
  }
  const auto& o = c.obstacles[static_cast<std::size_t>(item - 2)];
  const Vec3<S> diff = p - o.center;
  const S d = diff.norm();
  n = d > S(1e-12) ? Vec3<S>(diff / d) : Vec3<S>(S(0), S(0), S(1));
  return d - r - o.radius;
}
}  // namespace detail

// Collision barrier of the link spheres (links >= 2: the spheres on the base and link 1 cannot change
// their clearance). Requires forward_kinematics(q) to have run on `data`. Adds gradient / Gauss-Newton
// Hessian in q when kDerivs.
template <typename S, bool kDerivs>
inline S collision_cost(const model::ArmModel<S>& m, const PandaCostParams<S>& c, model::ArmData<S>& data,
                        PandaCostScratch<S>& w, model::JointVec<S>* g, Mat<S, kJoints, kJoints>* h) noexcept {
  if (!(c.w_collision > S(0))) return S(0);
  model::link_sphere_centers(m, data, w.centers);
  S cost = S(0);
  const int items = 2 + c.obstacle_count;
  for (int k = 0; k < model::kLinkSpheres; ++k) {
    const auto& sp = m.link_spheres[static_cast<std::size_t>(k)];
    if (sp.link < 2) continue;
    bool have_jacobian = false;
    for (int item = 0; item < items; ++item) {
      if (item == 1 && !c.table_enabled) continue;
      Vec3<S> n;
      const S d = detail::clearance(c, item, w.centers[static_cast<std::size_t>(k)], sp.radius, n);
      const S v = c.collision_margin - d;
      if (!(v > S(0))) continue;
      cost += S(0.5) * c.w_collision * v * v;
      if constexpr (kDerivs) {
        if (!have_jacobian) {
          (void)model::point_jacobian(m, data, sp.link, sp.center, w.jp);
          have_jacobian = true;
        }
        const Vec<S, kJoints> dd = w.jp.transpose() * n;  // d clearance / dq
        *g -= c.w_collision * v * dd;
        h->noalias() += c.w_collision * dd * dd.transpose();
      }
    }
  }
  return cost;
}

// Column i of d(J_lin(q) w)/dq for the TCP: sum_j w_j dJ_j/dq_i, with dJ_j/dq_i = z_min(i,j) x J_max(i,j)
// (revolute chain; J from tcp_jacobian: linear rows 0..2, axes z in rows 3..5).
template <typename S>
inline void tcp_jacobian_times_vector_derivative(const Mat<S, 6, kJoints>& J, const model::JointVec<S>& w,
                                                 Mat<S, 3, kJoints>& out) noexcept {
  for (int i = 0; i < kJoints; ++i) {
    Vec3<S> col = Vec3<S>::Zero();
    const Vec3<S> zi = J.template block<3, 1>(3, i);
    const Vec3<S> Ji = J.template block<3, 1>(0, i);
    for (int j = 0; j < kJoints; ++j) {
      if (i <= j) col += w(j) * zi.cross(Vec3<S>(J.template block<3, 1>(0, j)));
      else col += w(j) * Vec3<S>(J.template block<3, 1>(3, j)).cross(Ji);
    }
    out.col(i) = col;
  }
}

// Hessian of lambda . p_tcp(q) (7 x 7): H_ij = lambda . (z_min(i,j) x J_max(i,j)).
template <typename S>
inline void tcp_position_hessian_contracted(const Mat<S, 6, kJoints>& J, const Vec3<S>& lambda,
                                            Mat<S, kJoints, kJoints>& H) noexcept {
  for (int i = 0; i < kJoints; ++i)
    for (int j = i; j < kJoints; ++j) {
      const Vec3<S> zi = J.template block<3, 1>(3, i);
      const S v = lambda.dot(zi.cross(Vec3<S>(J.template block<3, 1>(0, j))));
      H(i, j) = v;
      H(j, i) = v;
    }
}

}  // namespace retro::ddp
