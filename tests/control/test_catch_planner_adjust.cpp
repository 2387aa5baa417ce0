// The sensitivity adjustment as the catch planner applies it (control/ddp_catch_planner.hpp), on plans
// computed here by the planner's own DDP.
// Step control: the first-order step is tried at 1, 1/2, .. of its length on the true catch cost under
// the posterior. Against the plain step (line_search_steps = 0):
// - it never ends above the cost of not adjusting, nor above the plain step (it includes both);
// - where the linear model is good (a converged plan, a 5 mm move) it takes the whole step, bit for bit;
// - where it is not (the stretched arm of a short throw), the plain step raises the cost and the
//   controlled one lowers it, and the controlled plan's hand ends nearer the moved target; the
//   linearisation is then reported stale.
// The hand-velocity part of the target: a moved ball velocity changes the plan in the direction of a
// DDP re-solve (cosine) and brings the plan's end hand velocity nearer the new wanted one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "retro/control/ddp_catch_planner.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace {

using namespace retro;
constexpr int kT = 50;
using Planner = control::DdpCatchPlanner<double, kT>;
using BeliefT = Planner::BeliefT;
using JV = Vec<double, 7>;

// A belief whose mean moves on a straight line to `end` (only the end carries cost weight).
BeliefT line_belief(const Vec3<double>& end, double t0, double dt) {
  BeliefT b;
  b.t0_s = t0;
  b.dt_s = dt;
  for (int k = 0; k <= kT; ++k) {
    b[k].mean = end + Vec3<double>(2.0 * (kT - k) / kT, 0.0, 0.0);
    b[k].covariance = Mat3<double>::Identity() * 1e-4;
  }
  return b;
}

struct Case {
  double cost_none = 0, cost_plain = 0, cost_controlled = 0;
  double step = 0;          // the controlled step's length
  double end_error_plain = 0, end_error_controlled = 0;  // |TCP(x_T) - moved target|, m
  bool plain_equals_controlled = false;
  bool stale = false;  // linearisation_stale() after the controlled step
};

// Solve to convergence from home for a prior and an intercept (its velocity sets the wanted hand
// velocity), cold or warm-started from the planner's previous solution, and export the plan.
void solve(Planner& planner, const BeliefT& prior, const control::Intercept<double>& ic, Planner::PlanT& plan,
           control::SolveKind kind = control::SolveKind::cold) {
  const JV q0 = control::ControllerSettings<double>{}.q_home;
  ASSERT_EQ(planner.begin(q0, JV::Zero(), 0.0, prior, ic, kind), control::PlannerStatus::in_progress);
  control::PlannerStatus st = control::PlannerStatus::in_progress;
  for (int i = 0; i < 1000 && st == control::PlannerStatus::in_progress; ++i) st = planner.iterate(10);
  ASSERT_EQ(st, control::PlannerStatus::ready);
  ASSERT_TRUE(planner.export_plan(plan));
}

// Plans to `target` over `horizon_s` from home (max_iterations DDP steps), moves the target by `shift`
// and adjusts once with the plain and once with the controlled step.
Case run_case(const Vec3<double>& target, const Vec3<double>& shift, double horizon_s, int max_iterations) {
  const auto arm = model::make_panda<double>();
  Case c;
  Vec3<double> ends[2];
  Planner::PlanT plans[2];
  for (int variant = 0; variant < 2; ++variant) {
    auto planner = std::make_unique<Planner>(arm);
    control::PlannerSettings<double> ps;
    ps.ddp.max_iterations = max_iterations;
    ps.adjust_line_search_steps = variant == 0 ? 0 : 6;
    planner->configure(ps);
    const double dt = horizon_s / kT;
    const BeliefT prior = line_belief(target, 0.0, dt);
    control::Intercept<double> ic;
    ic.found = true;
    ic.time_s = horizon_s;
    ic.point_m = target;
    ic.velocity_m_s = Vec3<double>(-3.0, 0.0, -2.0);
    auto& plan = plans[variant];
    solve(*planner, prior, ic, plan);
    BeliefT post = prior;
    for (int k = 0; k <= kT; ++k) post[k].mean += shift;
    const Vec3<double> moved = target + shift;
    const Vec3<double> v_hand = planner->problem().hand_velocity_m_s;
    const Vec<double, 14> x0 = plan.x[0];
    c.cost_none = planner->cost_of(x0, plan.u, dt, moved, v_hand);
    EXPECT_EQ(planner->adjust(control::Method::retro_sensitivity, post, ic, 0.0, plan), control::PlannerStatus::ready);
    const double cost = planner->cost_of(x0, plan.u, dt, moved, v_hand);
    (variant == 0 ? c.cost_plain : c.cost_controlled) = cost;
    if (variant == 1) {
      c.step = planner->last_adjust_step();
      c.stale = planner->linearisation_stale();
    }
    model::ArmData<double> d;
    model::forward_kinematics(arm, d, JV(plan.x[kT].head<7>()));
    ends[variant] = d.tcp_position;
    (variant == 0 ? c.end_error_plain : c.end_error_controlled) = (d.tcp_position - moved).norm();
  }
  c.plain_equals_controlled = true;
  for (int k = 0; k < kT; ++k)
    c.plain_equals_controlled = c.plain_equals_controlled && plans[0].u[static_cast<std::size_t>(k)] == plans[1].u[static_cast<std::size_t>(k)];
  if (std::getenv("RETRO_TEST_VERBOSE") != nullptr)
    std::printf("none %.6g plain %.6g controlled %.6g step %g end error plain %.4f controlled %.4f\n", c.cost_none,
                c.cost_plain, c.cost_controlled, c.step, c.end_error_plain, c.end_error_controlled);
  return c;
}

TEST(CatchPlannerAdjust, TakesTheWholeStepWhereTheLinearModelHolds) {
  const Case c = run_case(Vec3<double>(0.5, 0.1, 0.5), Vec3<double>(0.0, 0.005, 0.0), 0.7, 200);
  EXPECT_EQ(c.step, 1.0);
  EXPECT_FALSE(c.stale);
  EXPECT_TRUE(c.plain_equals_controlled);
  EXPECT_LT(c.cost_controlled, c.cost_none);
}

TEST(CatchPlannerAdjust, DampsTheStepThatWouldRaiseTheCost) {
  // Far to the side (0.73 m from the shoulder), 60 DDP steps as in the controller: the plain step
  // roughly triples the cost (measured 34.7 -> 118.5); the controlled one is shorter and lowers it.
  const Case c = run_case(Vec3<double>(0.65, 0.25, 0.45), Vec3<double>(-0.05, 0.0, 0.03), 0.7, 60);
  EXPECT_GT(c.cost_plain, 2.0 * c.cost_none);
  EXPECT_LT(c.step, 0.25);  // below PlannerSettings::stale_below_step
  EXPECT_GT(c.step, 0.0);
  EXPECT_TRUE(c.stale);
  EXPECT_LT(c.cost_controlled, c.cost_none);
  EXPECT_LT(c.end_error_controlled, c.end_error_plain);
}

TEST(CatchPlannerAdjust, NeverAboveNoAdjustmentOrThePlainStep) {
  const Vec3<double> targets[] = {{0.5, 0.1, 0.5}, {0.52, -0.3, 0.57}, {0.65, 0.25, 0.45}, {0.35, -0.4, 0.7}};
  const Vec3<double> shifts[] = {{0.0, 0.04, 0.02}, {0.03, -0.03, 0.0}, {-0.05, 0.0, 0.03}};
  for (const auto& t : targets) {
    for (const auto& s : shifts) {
      for (const double h : {0.45, 0.7}) {
        const Case c = run_case(t, s, h, 60);
        EXPECT_LE(c.cost_controlled, c.cost_none) << t.transpose() << " / " << s.transpose() << " / " << h;
        EXPECT_LE(c.cost_controlled, c.cost_plain) << t.transpose() << " / " << s.transpose() << " / " << h;
      }
    }
  }
}

TEST(CatchPlannerAdjust, HandVelocityTargetMovesThePlanLikeAReSolve) {
  const auto arm = model::make_panda<double>();
  control::PlannerSettings<double> ps;
  ps.ddp.max_iterations = 200;
  const double h = 0.7;
  const Vec3<double> target(0.5, 0.1, 0.5);
  const BeliefT prior = line_belief(target, 0.0, h / kT);
  control::Intercept<double> ic;
  ic.found = true;
  ic.time_s = h;
  ic.point_m = target;
  ic.velocity_m_s = Vec3<double>(-3.0, 0.0, -2.0);  // wanted hand velocity 0.4 x: (-1.2, 0, -0.8) m/s
  control::Intercept<double> ic2 = ic;
  ic2.velocity_m_s = Vec3<double>(-3.0, 1.0, -2.0);  // the ball comes in 1 m/s more sideways

  auto planner = std::make_unique<Planner>(arm);
  planner->configure(ps);
  Planner::PlanT plan;
  solve(*planner, prior, ic, plan);
  const Planner::PlanT before = plan;
  // posterior = prior: only the velocity part of the target moves
  ASSERT_EQ(planner->adjust(control::Method::retro_sensitivity, prior, ic2, 0.0, plan), control::PlannerStatus::ready);
  const Vec3<double> v_new = planner->problem().hand_velocity_m_s;
  EXPECT_NEAR(v_new.y(), 0.4, 1e-12);  // 0.4 x 1, under the 1.5 m/s cap (|v| = 1.497)

  // The reference: the DDP re-solved for the new velocity, warm-started from the first solution (the
  // same local optimum's neighbourhood; a cold start may find another one).
  auto resolved = std::make_unique<Planner>(arm);
  resolved->configure(ps);
  Planner::PlanT ref;
  solve(*resolved, prior, ic, ref);
  solve(*resolved, prior, ic2, ref, control::SolveKind::warm);

  double dot = 0, n_adj = 0, n_ref = 0;
  for (int k = 0; k < kT; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const JV a = plan.u[i] - before.u[i];
    const JV r = ref.u[i] - before.u[i];
    dot += a.dot(r);
    n_adj += a.squaredNorm();
    n_ref += r.squaredNorm();
  }
  const double cosine = dot / std::sqrt(n_adj * n_ref);
  // the plan's end hand velocity, before and after, against the new wanted one
  const auto end_velocity = [&arm](const Planner::PlanT& p) {
    model::ArmData<double> d;
    Mat<double, 3, 7> J;
    model::tcp_position_jacobian(arm, d, JV(p.x[kT].head<7>()), J);
    return Vec3<double>(J * p.x[kT].tail<7>());
  };
  const double err_before = (end_velocity(before) - v_new).norm();
  const double err_after = (end_velocity(plan) - v_new).norm();
  const double err_ref = (end_velocity(ref) - v_new).norm();
  if (std::getenv("RETRO_TEST_VERBOSE") != nullptr)
    std::printf("cosine %.4f |du| %.4g / re-solve %.4g; end hand velocity error %.4f -> %.4f (re-solve %.4f)\n", cosine,
                std::sqrt(n_adj), std::sqrt(n_ref), err_before, err_after, err_ref);
  EXPECT_GT(cosine, 0.9);
  // at least half of the re-solve's reduction of the end hand-velocity error
  EXPECT_GT(err_before - err_after, 0.5 * (err_before - err_ref));
}

}  // namespace
