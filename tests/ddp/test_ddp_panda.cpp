// The shipped Panda problems: derivatives against central finite differences, solves (both forms),
// limits, monotone cost, determinism, zero allocation, full DDP vs iLQR, warm start, robustness.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <random>

#include "panda_fixtures.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"

namespace {
using namespace retro;
using namespace retro::ddp;
using namespace retro::ddp::testing;

// Central-difference check of every first derivative a problem reports at (x, u).
template <typename P>
void check_derivatives(const P& p, const StateOf<P>& x, const ControlOf<P>& u, double tol) {
  constexpr int NX = P::NX, NU = P::NU;
  typename P::Data d;
  Mat<double, NX, NX> fx, lxx;
  Mat<double, NX, NU> fu;
  Vec<double, NX> lx;
  Vec<double, NU> lu;
  Mat<double, NU, NU> luu;
  Mat<double, NU, NX> lux;
  RunningDerivatives<double, NX, NU> rd{fx, fu, lx, lu, lxx, luu, lux};
  const double l0 = p.running_derivatives(d, x, u, 0, rd);
  Vec<double, NX> xn;
  EXPECT_NEAR(l0, p.running(d, x, u, 0, xn), 1e-12 * (1 + std::abs(l0)));
  const double h = 1e-6;
  for (int i = 0; i < NX; ++i) {
    StateOf<P> xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    Vec<double, NX> fp, fm;
    const double lp = p.running(d, xp, u, 0, fp), lm = p.running(d, xm, u, 0, fm);
    EXPECT_LT(((fp - fm) / (2 * h) - fx.col(i)).cwiseAbs().maxCoeff(), tol) << "f_x col " << i;
    EXPECT_NEAR((lp - lm) / (2 * h), lx(i), tol * (1 + std::abs(lx(i)))) << "l_x " << i;
  }
  for (int i = 0; i < NU; ++i) {
    ControlOf<P> up = u, um = u;
    up(i) += h;
    um(i) -= h;
    Vec<double, NX> fp, fm;
    const double lp = p.running(d, x, up, 0, fp), lm = p.running(d, x, um, 0, fm);
    EXPECT_LT(((fp - fm) / (2 * h) - fu.col(i)).cwiseAbs().maxCoeff(), tol) << "f_u col " << i;
    EXPECT_NEAR((lp - lm) / (2 * h), lu(i), tol * (1 + std::abs(lu(i)))) << "l_u " << i;
  }
  Vec<double, NX> tx;
  Mat<double, NX, NX> txx;
  const double t0 = p.terminal_derivatives(d, x, tx, txx);
  EXPECT_NEAR(t0, p.terminal(d, x), 1e-12 * (1 + std::abs(t0)));
  for (int i = 0; i < NX; ++i) {
    StateOf<P> xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    EXPECT_NEAR((p.terminal(d, xp) - p.terminal(d, xm)) / (2 * h), tx(i), tol * (1 + std::abs(tx(i))))
        << "terminal l_x " << i;
  }
}

// A configuration near limits and obstacles so that every penalty is active.
template <typename P>
void activate_all_penalties(P& p) {
  p.cost.w_joint_limit = 10.0;
  p.cost.joint_limit_margin = 0.3;
  p.cost.w_collision = 50.0;
  p.cost.collision_margin = 0.3;
  p.cost.floor_z = 0.2;
  p.cost.table_enabled = true;
  p.cost.table_min = Vec3<double>(0.2, -0.5, 0.0);
  p.cost.table_max = Vec3<double>(0.9, 0.5, 0.25);
  p.cost.obstacle_count = 1;
  p.cost.obstacles[0].center = Vec3<double>(0.4, 0.1, 0.5);
  p.cost.obstacles[0].radius = 0.1;
}

TEST(DdpPanda, TorqueFormDerivativesMatchFiniteDifferences) {
  auto p = reference_torque_problem();
  activate_all_penalties(*p);
  p->cost.w_tcp_velocity_terminal = 3.0;
  p->cost.tcp_velocity_target = Vec3<double>(0.1, -0.2, 0.3);
  Vec<double, 14> x;
  x << 2.7, -1.2, 0.3, -2.9, 0.2, 1.9, 0.9, 0.5, -0.4, 0.3, 0.7, -0.2, 0.1, 0.6;
  Vec<double, 7> u;
  u << 5.0, -10.0, 3.0, 4.0, -1.0, 0.5, 0.2;
  check_derivatives(*p, x, u, 2e-6);
}

TEST(DdpPanda, PaperFormDerivativesAndFkHessianMatchFiniteDifferences) {
  auto p = reference_paper_problem();
  activate_all_penalties(*p);
  p->cost.w_tcp_running = 2.0;
  p->cost.w_state_running = 0.1;
  Paper::Data d;
  const model::JointVec<double> q(2.7, -1.2, 0.3, -2.9, 0.2, 1.9, 0.9);
  const Vec<double, 13> x = p->initial_state(d, q);
  Vec<double, 7> u;
  u << 0.5, -1.0, 0.3, 0.4, -0.1, 0.5, 0.2;
  check_derivatives(*p, x, u, 2e-6);
  // lambda . d2 f against finite differences of lambda . f_x and lambda . f_u.
  Vec<double, 13> lambda = Vec<double, 13>::LinSpaced(13, -1.0, 2.0);
  Mat<double, 13, 13> hxx = Mat<double, 13, 13>::Zero();
  Mat<double, 7, 13> hux = Mat<double, 7, 13>::Zero();
  Mat<double, 7, 7> huu = Mat<double, 7, 7>::Zero();
  p->dynamics_hessian(d, x, u, 0, lambda, hxx, hux, huu);
  auto grads = [&](const Vec<double, 13>& xx, const Vec<double, 7>& uu, Vec<double, 13>& gx, Vec<double, 7>& gu) {
    Mat<double, 13, 13> fx, lxx;
    Mat<double, 13, 7> fu;
    Vec<double, 13> lx;
    Vec<double, 7> lu;
    Mat<double, 7, 7> luu;
    Mat<double, 7, 13> lux;
    RunningDerivatives<double, 13, 7> rd{fx, fu, lx, lu, lxx, luu, lux};
    (void)p->running_derivatives(d, xx, uu, 0, rd);
    gx = fx.transpose() * lambda;
    gu = fu.transpose() * lambda;
  };
  const double h = 1e-6;
  for (int i = 0; i < 7; ++i) {
    Vec<double, 13> xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    Vec<double, 13> gxp, gxm;
    Vec<double, 7> gup, gum;
    grads(xp, u, gxp, gup);
    grads(xm, u, gxm, gum);
    EXPECT_LT(((gxp - gxm) / (2 * h) - hxx.col(i)).cwiseAbs().maxCoeff(), 1e-6) << "H_xx col " << i;
    EXPECT_LT(((gup - gum) / (2 * h) - hux.col(i)).cwiseAbs().maxCoeff(), 1e-6) << "H_ux col " << i;
    Vec<double, 7> up = u, um = u;
    up(i) += h;
    um(i) -= h;
    grads(x, up, gxp, gup);
    grads(x, um, gxm, gum);
    EXPECT_LT(((gup - gum) / (2 * h) - huu.col(i)).cwiseAbs().maxCoeff(), 1e-6) << "H_uu col " << i;
  }
}

constexpr int kT = 50;

TEST(DdpPanda, TorqueFormReachesTargetWithinTorqueLimits) {
  auto p = reference_torque_problem();
  auto s = std::make_unique<Solver<Torque, kT>>();
  const Vec<double, 14> x0 = Torque::initial_state(p->cost.q_ref, model::JointVec<double>::Zero());
  cold_start(s->solution, p->cost.u_ref);
  const SolverStatus st = s->solve(*p, x0);
  ASSERT_EQ(st, SolverStatus::converged) << to_string(st);
  Torque::Data d;
  (void)model::forward_kinematics(p->model, d.arm, Vec<double, 7>(s->solution.x_bar[kT].head<7>()));
  EXPECT_LT((d.arm.tcp_position - p->cost.target).norm(), 0.05);
  for (const auto& u : s->solution.u_bar) {
    EXPECT_TRUE((u.array() <= p->model.tau_max.array()).all());
    EXPECT_TRUE((u.array() >= -p->model.tau_max.array()).all());
  }
  // Accepted iterations never increase the cost (slices of one step each).
  auto b = std::make_unique<Solver<Torque, kT>>();
  cold_start(b->solution, p->cost.u_ref);
  SolverStatus sb = begin(*p, b->settings, b->workspace, b->solution, x0);
  double last = b->solution.cost;
  while (sb == SolverStatus::in_progress) {
    sb = iterate(*p, b->settings, b->workspace, b->solution, 1);
    EXPECT_LE(b->solution.cost, last);
    last = b->solution.cost;
  }
  EXPECT_EQ(sb, st);
  EXPECT_EQ(b->solution.cost, s->solution.cost);  // slices give the same bits as one solve
}

TEST(DdpPanda, PaperFormRespectsVelocityLimitsExactlyAndFullDdpAgrees) {
  auto p = reference_paper_problem();
  p->velocity_scale = 0.1;  // tight box so that it is active
  p->cost.w_joint_limit = 1.0;
  auto s = std::make_unique<Solver<Paper, kT>>();
  const Vec<double, 13> x0 = p->initial_state(s->workspace.data, model::panda_home<double>());
  cold_start(s->solution, Vec<double, 7>::Zero());
  s->settings.stop_expected_reduction = 1e-12;
  ASSERT_EQ(s->solve(*p, x0), SolverStatus::converged);
  int clamped = 0;
  for (const auto& u : s->solution.u_bar) {
    for (int i = 0; i < 7; ++i) {
      const double lim = 0.1 * p->model.qd_max(i);
      ASSERT_LE(std::abs(u(i)), lim);
      clamped += std::abs(u(i)) == lim;
    }
  }
  EXPECT_GT(clamped, 0);
  auto f = std::make_unique<Solver<Paper, kT>>();
  f->settings = s->settings;
  f->settings.mode = SolverMode::full_ddp;
  cold_start(f->solution, Vec<double, 7>::Zero());
  ASSERT_EQ(f->solve(*p, x0), SolverStatus::converged);
  EXPECT_NEAR(f->solution.cost, s->solution.cost, 1e-8 * s->solution.cost);
  for (int t = 0; t < kT; ++t)
    EXPECT_LT((f->solution.u_bar[static_cast<std::size_t>(t)] - s->solution.u_bar[static_cast<std::size_t>(t)])
                  .cwiseAbs()
                  .maxCoeff(),
              1e-4);
}

TEST(DdpPanda, SolveIsAllocationFreeAndBitIdentical) {
  auto p = reference_torque_problem();
  const Vec<double, 14> x0 = Torque::initial_state(p->cost.q_ref, model::JointVec<double>::Zero());
  auto s = std::make_unique<Solver<Torque, kT>>();
  std::uint64_t first = 0;
  for (int rep = 0; rep < 3; ++rep) {
    cold_start(s->solution, p->cost.u_ref);
    SolverStatus st = SolverStatus::not_started;
    RETRO_EXPECT_NO_ALLOCATION(st = s->solve(*p, x0));
    EXPECT_EQ(st, SolverStatus::converged);
    retro::test::BitHash h;
    for (int t = 0; t < kT; ++t) {
      h.add(s->solution.u_bar[static_cast<std::size_t>(t)]);
      h.add(s->solution.K[static_cast<std::size_t>(t)]);
      h.add(s->solution.V_xx[static_cast<std::size_t>(t)]);
    }
    h.add(s->solution.cost);
    if (rep == 0) first = h.value();
    EXPECT_EQ(h.value(), first) << "repeat " << rep;
  }
}

TEST(DdpPanda, WarmStartAfterFiveCentimetreMoveNeedsNoMoreIterations) {
  auto p = reference_torque_problem();
  const Vec<double, 14> x0 = Torque::initial_state(p->cost.q_ref, model::JointVec<double>::Zero());
  auto s = std::make_unique<Solver<Torque, kT>>();
  cold_start(s->solution, p->cost.u_ref);
  ASSERT_EQ(s->solve(*p, x0), SolverStatus::converged);
  p->cost.target.x() += 0.05;
  auto cold = std::make_unique<Solver<Torque, kT>>();
  cold_start(cold->solution, p->cost.u_ref);
  ASSERT_EQ(cold->solve(*p, x0), SolverStatus::converged);
  ASSERT_EQ(s->solve(*p, x0), SolverStatus::converged);  // warm: u_bar of the previous solve
  EXPECT_LE(s->solution.iterations, cold->solution.iterations);
  EXPECT_NEAR(s->solution.cost, cold->solution.cost, 1e-6 * cold->solution.cost);
}

}  // namespace
