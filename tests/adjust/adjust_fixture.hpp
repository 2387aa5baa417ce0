#pragma once
// Test problems for the RETRO adjustment with independent references (no DDP solver needed):
// a 3-axis double integrator (x = [q; qd], u = qdd) whose cost is
//   J = sum_t 1/2 u_t^T R u_t + sum_{t=1..T} 1/2 (h(q_t) - o_t)^T W_t (h(q_t) - o_t),
// with h(q) = q (linear-quadratic: the optimum is linear in the targets) or
// h(q) = q + a [sin q1, sin q2, sin q0] (nonlinear task map: the optimum moves nonlinearly).
// The reference optimum is a dense Newton solve over the stacked control vector (the "closed form"
// for LQ, where one Newton step is exact); the nominal's DDP terms come from one exact backward pass.
#include <cmath>
#include <memory>

#include <Eigen/Dense>

#include "retro/adjust/nominal.hpp"
#include "retro/belief/gaussian3.hpp"

namespace retro::adjust::test {

constexpr int kNX = 6;
constexpr int kNU = 3;
constexpr int kT = 20;
using NominalT = Nominal<double, kNX, kNU, kT>;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;
using Targets = std::array<Eigen::Vector3d, kT + 1>;
using Beliefs = std::array<belief::Gaussian3<double>, kT + 1>;

struct Problem {
  double dt = 0.05;
  double a = 0.0;        // nonlinearity of the task map (0: LQ)
  double r = 1.0;        // R = r I
  double w_run = 1.0;    // W_t = w_run I for t = 1..T-1
  double w_term = 10.0;  // W_T = w_term I
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::Matrix<double, 6, 3> B = Eigen::Matrix<double, 6, 3>::Zero();
  Eigen::Matrix<double, 6, 1> x0 = Eigen::Matrix<double, 6, 1>::Zero();

  Problem() { set_dt(dt); }
  void set_dt(double h) {
    dt = h;
    A.setIdentity();
    A.block<3, 3>(0, 3) = h * Eigen::Matrix3d::Identity();
    B.setZero();
    B.block<3, 3>(0, 0) = 0.5 * h * h * Eigen::Matrix3d::Identity();
    B.block<3, 3>(3, 0) = h * Eigen::Matrix3d::Identity();
  }
  Eigen::Matrix3d weight(int t) const {
    if (t == 0) return Eigen::Matrix3d::Zero();
    return (t == kT ? w_term : w_run) * Eigen::Matrix3d::Identity();
  }
  Eigen::Vector3d h(const Eigen::Matrix<double, 6, 1>& x) const {
    const Eigen::Vector3d q = x.head<3>();
    return q + a * Eigen::Vector3d(std::sin(q(1)), std::sin(q(2)), std::sin(q(0)));
  }
  Eigen::Matrix<double, 3, 6> H(const Eigen::Matrix<double, 6, 1>& x) const {
    Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
    j.block<3, 3>(0, 0).setIdentity();
    j(0, 1) += a * std::cos(x(1));
    j(1, 2) += a * std::cos(x(2));
    j(2, 0) += a * std::cos(x(0));
    return j;
  }
  // sum_i r_i d^2 h_i / dx^2
  Eigen::Matrix<double, 6, 6> h_curvature(const Eigen::Matrix<double, 6, 1>& x, const Eigen::Vector3d& r) const {
    Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
    c(1, 1) = -a * std::sin(x(1)) * r(0);
    c(2, 2) = -a * std::sin(x(2)) * r(1);
    c(0, 0) = -a * std::sin(x(0)) * r(2);
    return c;
  }
  std::array<Eigen::Matrix<double, 6, 1>, kT + 1> rollout(const VecX& u) const {
    std::array<Eigen::Matrix<double, 6, 1>, kT + 1> x;
    x[0] = x0;
    for (int t = 0; t < kT; ++t) x[t + 1] = A * x[t] + B * u.segment<3>(3 * t);
    return x;
  }
  double cost(const VecX& u, const Targets& o) const {
    const auto x = rollout(u);
    double j = 0.5 * r * u.squaredNorm();
    for (int t = 1; t <= kT; ++t) {
      const Eigen::Vector3d e = h(x[t]) - o[t];
      j += 0.5 * e.dot(weight(t) * e);
    }
    return j;
  }
  double control_cost(const VecX& u) const { return 0.5 * r * u.squaredNorm(); }
  // d x_t / d U (6 x 3T)
  std::array<MatX, kT + 1> sensitivities() const {
    std::array<MatX, kT + 1> g;
    g[0] = MatX::Zero(6, 3 * kT);
    for (int t = 0; t < kT; ++t) {
      g[t + 1] = A * g[t];
      g[t + 1].block(0, 3 * t, 6, 3) += B;
    }
    return g;
  }
  // Newton's method on the stacked controls (exact Hessian, backtracking), from u_init.
  VecX solve(const Targets& o, VecX u) const {
    const auto g = sensitivities();
    for (int it = 0; it < 100; ++it) {
      const auto x = rollout(u);
      VecX grad = r * u;
      MatX hess = r * MatX::Identity(3 * kT, 3 * kT);
      for (int t = 1; t <= kT; ++t) {
        const Eigen::Matrix<double, 3, 6> hj = H(x[t]);
        const Eigen::Vector3d res = weight(t) * (h(x[t]) - o[t]);
        const Eigen::Matrix<double, 6, 6> lxx = hj.transpose() * weight(t) * hj + h_curvature(x[t], res);
        grad += g[t].transpose() * (hj.transpose() * res);
        hess += g[t].transpose() * lxx * g[t];
      }
      const VecX step = hess.ldlt().solve(-grad);
      double alpha = 1.0;
      const double j0 = cost(u, o);
      while (alpha > 1e-8 && cost(u + alpha * step, o) > j0 + 1e-4 * alpha * grad.dot(step)) alpha *= 0.5;
      u += alpha * step;
      if (step.norm() < 1e-15 * (1.0 + u.norm())) break;
      if (it > 3 && grad.norm() < 1e-14) break;
    }
    return u;
  }
  // Fills a Nominal at controls u for targets o, with one exact DDP backward pass (full Hessians).
  void make_nominal(const VecX& u, const Targets& o, NominalT& n) const {
    const auto x = rollout(u);
    n.dt_s = dt;
    n.t0_s = 0.0;
    for (int t = 0; t <= kT; ++t) {
      n.x_bar[t] = x[t];
      n.task_point[t] = h(x[t]);
      n.task_jacobian[t] = H(x[t]);
      n.target_weight[t] = weight(t);
    }
    auto lx = [&](int t) -> Eigen::Matrix<double, 6, 1> {
      return H(x[t]).transpose() * (weight(t) * (h(x[t]) - o[t]));
    };
    auto lxx = [&](int t) -> Eigen::Matrix<double, 6, 6> {
      const Eigen::Vector3d res = weight(t) * (h(x[t]) - o[t]);
      return H(x[t]).transpose() * weight(t) * H(x[t]) + h_curvature(x[t], res);
    };
    Eigen::Matrix<double, 6, 1> vx = lx(kT);
    Eigen::Matrix<double, 6, 6> vxx = lxx(kT);
    for (int t = kT - 1; t >= 0; --t) {
      const Eigen::Vector3d ut = u.segment<3>(3 * t);
      const Eigen::Matrix<double, 6, 1> qx = lx(t) + A.transpose() * vx;
      const Eigen::Vector3d qu = r * ut + B.transpose() * vx;
      const Eigen::Matrix<double, 6, 6> qxx = lxx(t) + A.transpose() * vxx * A;
      const Eigen::Matrix3d quu = r * Eigen::Matrix3d::Identity() + B.transpose() * vxx * B;
      const Eigen::Matrix<double, 3, 6> qux = B.transpose() * vxx * A;
      const Eigen::Matrix<double, 3, 6> k_fb = -quu.ldlt().solve(qux);
      const Eigen::Vector3d k_ff = -quu.ldlt().solve(qu);
      n.f_x[t] = A;
      n.f_u[t] = B;
      n.K[t] = k_fb;
      n.Q_uu[t] = quu;
      n.l_uu[t] = r * Eigen::Matrix3d::Identity();
      n.u_bar[t] = ut;
      n.u_free[t].setOnes();
      vx = qx + k_fb.transpose() * quu * k_ff + k_fb.transpose() * qu + qux.transpose() * k_ff;
      vxx = qxx + k_fb.transpose() * quu * k_fb + k_fb.transpose() * qux + qux.transpose() * k_fb;
      vxx = 0.5 * (vxx + vxx.transpose()).eval();
    }
    ++n.linearisation_revision;
    ++n.plan_revision;
  }
};

// A straight ball path ending at the intercept, as a belief with isotropic covariance sigma^2.
inline Targets ball_path(const Eigen::Vector3d& end, const Eigen::Vector3d& start = Eigen::Vector3d(0.2, 0.1, -0.1)) {
  Targets o;
  for (int t = 0; t <= kT; ++t) o[t] = start + (end - start) * (double(t) / kT);
  return o;
}

inline Beliefs beliefs_from(const Targets& o, double sigma) {
  Beliefs b;
  for (int t = 0; t <= kT; ++t) {
    b[t].mean = o[t];
    b[t].covariance = sigma * sigma * Eigen::Matrix3d::Identity();
  }
  return b;
}

inline VecX stack(const std::array<Eigen::Vector3d, kT>& d) {
  VecX v(3 * kT);
  for (int t = 0; t < kT; ++t) v.segment<3>(3 * t) = d[t];
  return v;
}

}  // namespace retro::adjust::test
