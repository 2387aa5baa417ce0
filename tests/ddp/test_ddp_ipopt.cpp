// The DDP optimum against Ipopt (an independent interior-point NLP solver) on the same single-shooting
// transcription: minimise J(u_0..u_{T-1}) = sum_t l(x_t, u_t, t) + l_T(x_T), x_{t+1} = f(x_t, u_t),
// subject to the control box. Ipopt gets J and its exact gradient (adjoint recursion over the problem's
// first derivatives, themselves checked against finite differences in test_ddp_panda.cpp) and builds its
// Gauss-Newton Hessian model from the linearised dynamics; nothing of the DDP machinery (backward pass, box QP, line search) is shared.
#include <gtest/gtest.h>

#include <IpIpoptApplication.hpp>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include "panda_fixtures.hpp"
#include "shooting_nlp.hpp"

namespace {
using namespace retro;
using namespace retro::ddp;
using namespace retro::ddp::testing;

template <typename P, int T>
void compare_with_ipopt(const P& p, const StateOf<P>& x0, const ControlOf<P>& u_init, bool expect_clamped) {
  auto s = std::make_unique<Solver<P, T>>();
  s->settings.stop_expected_reduction = 1e-18;
  s->settings.max_iterations = 500;
  cold_start(s->solution, u_init);
  const SolverStatus st = s->solve(p, x0);
  ASSERT_EQ(st, SolverStatus::converged) << to_string(st);

  const IpoptResult ip = solve_with_ipopt<P, T>(p, x0, repeated_controls<P, T>(u_init));
  ASSERT_TRUE(ip.initialised);
  EXPECT_TRUE(ip.solved()) << int(ip.status);

  EXPECT_NEAR(s->solution.cost, ip.cost, 1e-6 * std::abs(ip.cost));
  double max_du = 0;
  int clamped = 0;
  for (int t = 0; t < T; ++t) {
    ControlOf<P> lo, hi;
    p.control_bounds(t, lo, hi);
    for (int k = 0; k < P::NU; ++k) {
      const double u = s->solution.u_bar[static_cast<std::size_t>(t)](k);
      max_du = std::max(max_du, std::abs(u - ip.u[static_cast<std::size_t>(t * P::NU + k)]));
      clamped += (u == lo(k) || u == hi(k));
    }
  }
  EXPECT_LT(max_du, 1e-4);
  std::printf("  DDP cost %.12g (%d iterations), Ipopt cost %.12g, max |du| %.3g, clamped %d\n",
              s->solution.cost, s->solution.iterations, ip.cost, max_du, clamped);
  if (expect_clamped) {
    EXPECT_GT(clamped, 0) << "the comparison must exercise the control box";
  }
}

constexpr int kT = 20;

TEST(DdpIpopt, TorqueFormOptimumMatchesIpopt) {
  auto p = reference_torque_problem();
  p->dt = 0.02;
  p->cost.w_control = 1e-2;
  p->torque_scale = 0.25;  // makes the torque box active
  const Vec<double, 14> x0 = Torque::initial_state(p->cost.q_ref, model::JointVec<double>::Zero());
  compare_with_ipopt<Torque, kT>(*p, x0, p->cost.u_ref, true);
}

// The terminal TCP-velocity term and the joint-limit barrier (margin 0.8 rad: most joints start inside
// the barrier). This problem is non-convex with more than one local minimum: from the same cold start
// (u = g(q0)) DDP ends at cost 0.4065 and Ipopt at 0.3877, max |du| 30.7, both converged. Matching
// Ipopt's cold-start answer would assert the luck of the path, so the test checks what each solver
// claims instead, on the same transcription:
//   1. DDP's answer is a first-order KKT point of the NLP: the exact adjoint gradient of J (not the
//      backward pass) vanishes there (no control is clamped, so stationarity is the whole condition);
//   2. Ipopt started from DDP's answer (tolerance 1e-8: at 1e-10 it stays within 3e-7 of the answer but
//      does not certify it within 1000 iterations) does not lower the cost beyond 1e-6 relative and
//      stays within 1e-4 of it (a local minimum for Ipopt too, not a saddle or a stalled point);
//   3. the other way round, DDP warm-started from Ipopt's cold answer stays there (cost within 1e-6,
//      controls within 1e-4): both answers are local optima that each solver accepts.
TEST(DdpIpopt, TorqueFormWithTcpVelocityAndJointLimitsIsALocalOptimumForIpopt) {
  using P = Torque;
  constexpr int T = kT;
  auto p = reference_torque_problem();
  p->dt = 0.02;
  p->cost.w_control = 1e-2;
  p->cost.w_tcp_velocity_terminal = 1.0;
  p->cost.tcp_velocity_target = Vec3<double>(0.0, 0.0, 0.2);
  p->cost.w_joint_limit = 10.0;
  p->cost.joint_limit_margin = 0.8;
  const Vec<double, 14> x0 = P::initial_state(p->cost.q_ref, model::JointVec<double>::Zero());
  auto s = std::make_unique<Solver<P, T>>();
  s->settings.stop_expected_reduction = 1e-18;
  s->settings.max_iterations = 500;
  cold_start(s->solution, p->cost.u_ref);
  ASSERT_EQ(s->solve(*p, x0), SolverStatus::converged);
  int clamped = 0;
  for (const auto c : s->solution.clamped) clamped += c != 0u;
  ASSERT_EQ(clamped, 0) << "stationarity below assumes no active bound";

  // 1. Exact gradient of J at DDP's answer, relative to the gradient at the cold start.
  const std::vector<double> u_ddp = flatten_controls<P, T>(s->solution.u_bar);
  const std::vector<double> u_cold = repeated_controls<P, T>(p->cost.u_ref);
  Ipopt::SmartPtr<ShootingNlp<P, T>> nlp = new ShootingNlp<P, T>(*p, x0, u_ddp);
  std::vector<double> g(u_ddp.size()), g0(u_ddp.size());
  ASSERT_TRUE(nlp->eval_grad_f(Index(u_ddp.size()), u_ddp.data(), true, g.data()));
  ASSERT_TRUE(nlp->eval_grad_f(Index(u_cold.size()), u_cold.data(), true, g0.data()));
  double gmax = 0, g0max = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    gmax = std::max(gmax, std::abs(g[i]));
    g0max = std::max(g0max, std::abs(g0[i]));
  }
  EXPECT_LT(gmax, 1e-6 * g0max);

  // 2. Ipopt from DDP's answer.
  const IpoptResult from_ddp = solve_with_ipopt<P, T>(*p, x0, u_ddp, 1e-8);
  ASSERT_TRUE(from_ddp.initialised);
  EXPECT_TRUE(from_ddp.solved()) << int(from_ddp.status);
  EXPECT_GT(from_ddp.cost, s->solution.cost - 1e-6 * std::abs(s->solution.cost));
  double du_ddp = 0;
  for (std::size_t i = 0; i < u_ddp.size(); ++i) du_ddp = std::max(du_ddp, std::abs(from_ddp.u[i] - u_ddp[i]));
  EXPECT_LT(du_ddp, 1e-4);

  // 3. DDP from Ipopt's cold answer.
  const IpoptResult cold = solve_with_ipopt<P, T>(*p, x0, u_cold);
  ASSERT_TRUE(cold.solved()) << int(cold.status);
  auto w = std::make_unique<Solver<P, T>>();
  w->settings = s->settings;
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < P::NU; ++k)
      w->solution.u_bar[static_cast<std::size_t>(t)](k) = cold.u[static_cast<std::size_t>(t * P::NU + k)];
  ASSERT_EQ(w->solve(*p, x0), SolverStatus::converged);
  EXPECT_NEAR(w->solution.cost, cold.cost, 1e-6 * std::abs(cold.cost));
  const std::vector<double> u_w = flatten_controls<P, T>(w->solution.u_bar);
  double du_cold = 0;
  for (std::size_t i = 0; i < u_w.size(); ++i) du_cold = std::max(du_cold, std::abs(u_w[i] - cold.u[i]));
  EXPECT_LT(du_cold, 1e-4);
  std::printf("  DDP cold %.12g (%d it), |grad J| %.3g (cold start %.3g); Ipopt from DDP %.12g (%d it, max |du| %.3g)\n"
              "  Ipopt cold %.12g (%d it); DDP from Ipopt's answer %.12g (%d it, max |du| %.3g)\n",
              s->solution.cost, s->solution.iterations, gmax, g0max, from_ddp.cost, from_ddp.iterations, du_ddp,
              cold.cost, cold.iterations, w->solution.cost, w->solution.iterations, du_cold);
}

TEST(DdpIpopt, PaperFormOptimumMatchesIpopt) {
  auto p = reference_paper_problem();
  p->velocity_scale = 0.15;
  p->cost.w_joint_limit = 10.0;
  p->cost.w_collision = 100.0;
  p->cost.obstacle_count = 1;
  p->cost.obstacles[0].center = Vec3<double>(0.45, 0.1, 0.45);
  p->cost.obstacles[0].radius = 0.05;
  Paper::Data d;
  const Vec<double, 13> x0 = p->initial_state(d, model::panda_home<double>());
  compare_with_ipopt<Paper, kT>(*p, x0, Vec<double, 7>::Zero(), true);
}

}  // namespace
