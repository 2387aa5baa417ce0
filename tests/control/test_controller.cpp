// The catching controller on an ideal kinematic arm (the joints follow the command exactly) and an
// independent ballistic ball (RK4 with drag written here, camera noise from a seeded generator):
// every method brings the TCP to the ball; faults end in safe_stop; ticks are allocation-free and
// bit-reproducible.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"
#include "retro_test/draw3.hpp"

namespace {

using namespace retro;
using control::ControllerState;
using control::Method;
constexpr int kT = 50;
using Planner = control::DdpCatchPlanner<double, kT>;
using Controller = control::CatchingController<Planner, model::ArmModel<double>, model::ArmData<double>>;
using JV = Vec<double, 7>;

// Independent ball reference: explicit midpoint integration at 0.1 ms of p'' = g - k|v|v.
struct Ball {
  Eigen::Vector3d p, v;
  void advance(double dt, double k) {
    const int n = static_cast<int>(std::round(dt / 1e-4));
    const double h = dt / n;
    const Eigen::Vector3d g(0, 0, -9.81);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d a1 = g - k * v.norm() * v;
      const Eigen::Vector3d vm = v + 0.5 * h * a1;
      const Eigen::Vector3d am = g - k * vm.norm() * vm;
      p += h * vm;
      v += h * am;
    }
  }
};

struct World {
  model::ArmModel<double> arm = model::make_panda<double>();
  model::ArmData<double> data{};
  std::unique_ptr<Planner> planner = std::make_unique<Planner>(arm);
  std::unique_ptr<Controller> ctrl = std::make_unique<Controller>(*planner, arm, data);
};

// Throw from (3, y0, 1.3) aimed at `aim` with flight time tf (no-drag closed form; drag makes it fall short
// by a few cm, which the belief sees).
Ball make_throw(const Eigen::Vector3d& release, const Eigen::Vector3d& aim, double tf) {
  Ball b;
  b.p = release;
  b.v = (aim - release) / tf - 0.5 * Eigen::Vector3d(0, 0, -9.81) * tf;
  return b;
}

struct RunResult {
  double miss_m = 1e9;
  ControllerState final_state = ControllerState::idle;
  std::uint64_t hash = 0;
  control::ControllerStats stats{};
};

template <typename W>
RunResult run(W& w, Method method, Ball ball, std::uint64_t seed, bool check_alloc) {
  control::ControllerSettings<double> cs;
  cs.method = method;
  // the ideal kinematic arm below goes where it is commanded: the position interface
  cs.command_interface = control::CommandInterface::position;
  // The Cartesian-speed reflexes watch a real arm; this arm executes whatever a method commands, and the
  // baseline methods command hand speeds beyond the Panda's limit on these throws (on the plant the
  // sweep counts how often: docs/faults.md). Here only the reaching is tested.
  cs.reflexes.tcp_speed_mps = 0.0;
  cs.reflexes.elbow_speed_mps = 0.0;
  control::InterceptSettings<double> is;
  belief::BallTrackerModel<double> tm;
  tm.settings.measurement_sigma_m = 0.002;
  EXPECT_TRUE(w.ctrl->configure(cs, is, tm));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.002);
  const double k = tm.ball.drag_k();
  JV q = cs.q_home;
  JV qd = JV::Zero();
  RunResult r;
  test::BitHash hash;
  const double release_t = 0.05;
  if (method == Method::oracle) {
    // the truth: the ball's exact path, intercept chosen by the same rule on the exact state
    Ball truth = ball;
    const auto ic = control::choose_intercept(is, tm.ball, Vec3<double>(truth.p), Vec3<double>(truth.v), release_t,
                                              release_t + 0.1);
    w.ctrl->set_oracle_intercept(ic);
  }
  control::TickInput<double> in;
  control::TickOutput<double> out;
  for (int tick = 0; tick < 2500; ++tick) {
    const double t = tick * 1e-3;
    in.now_s = t;
    in.q = q;
    in.qd = qd;
    in.joint_stamp_s = t;
    in.observation_count = 0;
    if (t >= release_t && tick % 10 == 0) {
      auto& o = in.observations[0];
      o.t_s = t;
      o.position_m = ball.p + retro::test::draw3(noise, rng);
      o.valid = true;
      in.observation_count = 1;
    }
    if (check_alloc && tick > 0) {
      test::AllocationScope scope;
      w.ctrl->tick(in, out);
      EXPECT_EQ(scope.allocations(), 0u) << "tick " << tick;
    } else {
      w.ctrl->tick(in, out);
    }
    hash.add(out.value);
    // ideal arm: it is where it was commanded
    qd = (out.value - q) / 1e-3;
    q = out.value;
    model::forward_kinematics(w.arm, w.data, q);
    if (t >= release_t) {
      r.miss_m = std::min(r.miss_m, (w.data.tcp_position - ball.p).norm());
      ball.advance(1e-3, k);
    }
    if (out.finished || out.state == ControllerState::safe_stop) break;
  }
  r.final_state = w.ctrl->state();
  if (std::getenv("RETRO_TEST_VERBOSE") != nullptr)
    std::printf("  solver %s iterations %d cost %.4g adjust %s\n", ddp::to_string(w.planner->last_solver_status()),
                w.planner->solution().iterations, w.planner->solution().cost,
                adjust::to_string(w.planner->last_adjust_status()));
  r.hash = hash.value();
  r.stats = w.ctrl->stats();
  return r;
}

class ControllerMethods : public ::testing::TestWithParam<Method> {};

TEST_P(ControllerMethods, IdealArmReachesTheBall) {
  World w;
  const Eigen::Vector3d aims[] = {{0.5, 0.1, 0.5}, {0.45, -0.2, 0.6}, {0.6, 0.0, 0.45}};
  int i = 0;
  for (const auto& aim : aims) {
    const Ball b = make_throw(Eigen::Vector3d(3.0, 0.2 * (i - 1), 1.3), aim, 0.8 + 0.1 * i);
    const RunResult r = run(w, GetParam(), b, 11 + static_cast<std::uint64_t>(i), false);
    if (std::getenv("RETRO_TEST_VERBOSE") != nullptr)
      std::printf("%s throw %d miss %.4f plans %u replans %u adjustments %u kl_triggers %u state %s\n",
                  control::to_string(GetParam()), i, r.miss_m, r.stats.plans, r.stats.replans, r.stats.adjustments,
                  r.stats.kl_triggers, control::to_string(r.final_state));
    // The oracle, warm-start MPC and RETRO sensitivity bring the TCP within the plant's 4 cm catch radius.
    // The baselines that cold-start (multi-run DDP) and the paper form are measured, not asserted
    // (docs/controller.md reports their misses); they must still plan and never fault.
    const bool must_reach = GetParam() == Method::oracle || GetParam() == Method::warm_start_mpc ||
                            GetParam() == Method::retro_sensitivity;
    if (must_reach) {
      EXPECT_LT(r.miss_m, 0.04) << "throw " << i << " method " << control::to_string(GetParam());
    }
    EXPECT_LT(r.miss_m, 1.0);
    EXPECT_NE(r.final_state, ControllerState::safe_stop) << control::to_string(w.ctrl->fault());
    EXPECT_GE(r.stats.plans, 1u);
    ++i;
  }
}

INSTANTIATE_TEST_SUITE_P(AllMethods, ControllerMethods,
                         ::testing::Values(Method::oracle, Method::multi_run_ddp, Method::warm_start_mpc,
                                           Method::retro_paper, Method::retro_sensitivity),
                         [](const auto& info) { return std::string(control::to_string(info.param)); });

TEST(Controller, TicksAllocationFreeAndBitReproducible) {
  ASSERT_TRUE(test::allocation_counter_active());
  const Ball b = make_throw(Eigen::Vector3d(3.0, 0.1, 1.3), Eigen::Vector3d(0.5, 0.0, 0.55), 0.9);
  World w1;
  const RunResult a = run(w1, Method::retro_sensitivity, b, 5, true);
  World w2;
  const RunResult c = run(w2, Method::retro_sensitivity, b, 5, false);
  EXPECT_EQ(a.hash, c.hash);
  EXPECT_LT(a.miss_m, 0.04);
}

TEST(Controller, FaultsEndInSafeStop) {
  World w;
  control::ControllerSettings<double> cs;
  ASSERT_TRUE(w.ctrl->configure(cs, {}, {}));
  control::TickInput<double> in;
  control::TickOutput<double> out;
  in.q = cs.q_home;
  for (int k = 0; k < 3; ++k) {
    in.now_s = k * 1e-3;
    in.joint_stamp_s = in.now_s;
    w.ctrl->tick(in, out);
  }
  EXPECT_EQ(out.state, ControllerState::idle);
  in.q(2) = std::numeric_limits<double>::quiet_NaN();
  in.now_s += 1e-3;
  in.joint_stamp_s = in.now_s;
  w.ctrl->tick(in, out);
  EXPECT_EQ(out.state, ControllerState::safe_stop);
  EXPECT_EQ(out.fault, control::FaultReason::non_finite_joint_state);
  EXPECT_TRUE(out.request_quick_stop);
  EXPECT_TRUE(all_finite(out.value));

  // stale joint stamps
  ASSERT_TRUE(w.ctrl->configure(cs, {}, {}));
  in.q = cs.q_home;
  for (int k = 0; k < 20; ++k) {
    in.now_s = k * 1e-3;
    in.joint_stamp_s = 0.0;  // never advances
    w.ctrl->tick(in, out);
  }
  EXPECT_EQ(out.fault, control::FaultReason::stale_joint_state);

  // arm fault
  ASSERT_TRUE(w.ctrl->configure(cs, {}, {}));
  in.arm_fault = true;
  in.now_s = 0.0;
  w.ctrl->tick(in, out);
  EXPECT_EQ(out.fault, control::FaultReason::arm_fault);

  // invalid settings
  auto bad = cs;
  bad.control_period_s = -1.0;
  EXPECT_FALSE(w.ctrl->configure(bad, {}, {}));
  EXPECT_EQ(w.ctrl->state(), ControllerState::safe_stop);
}

// A planner whose RETRO adjustment fails part-way and leaves the executing plan corrupted (a NaN in its
// last node), as a bug or a flipped bit in the adjustment would: everything else is the real planner.
struct CorruptingPlanner {
  using Scalar = double;
  static constexpr int NX = Planner::NX;
  static constexpr int NU = Planner::NU;
  static constexpr int kHorizon = Planner::kHorizon;
  using BeliefT = belief::BeliefTrajectory<double, kHorizon>;
  using PlanT = control::Plan<double, NX, NU, kHorizon>;
  Planner& inner;
  int adjustments = 0;
  control::PlannerStatus begin(const JV& q, const JV& qd, double t0, const BeliefT& b,
                               const control::Intercept<double>& ic, control::SolveKind kind) noexcept {
    return inner.begin(q, qd, t0, b, ic, kind);
  }
  control::PlannerStatus iterate(int n) noexcept { return inner.iterate(n); }
  bool export_plan(PlanT& plan) noexcept { return inner.export_plan(plan); }
  control::PlannerStatus adjust(Method, const BeliefT&, const control::Intercept<double>&, double, PlanT& plan) noexcept {
    ++adjustments;
    plan.x[kHorizon](0) = std::numeric_limits<double>::quiet_NaN();
    return control::PlannerStatus::failed;
  }
  [[nodiscard]] Vec<double, NX> state_of(const JV& q, const JV& qd, const Vec3<double>& p) const noexcept {
    return inner.state_of(q, qd, p);
  }
  [[nodiscard]] bool linearisation_stale() const noexcept { return false; }
  // what run() prints with RETRO_TEST_VERBOSE
  [[nodiscard]] ddp::SolverStatus last_solver_status() const noexcept { return inner.last_solver_status(); }
  [[nodiscard]] const auto& solution() const noexcept { return inner.solution(); }
  [[nodiscard]] adjust::AdjustStatus last_adjust_status() const noexcept { return inner.last_adjust_status(); }
};

struct CorruptingWorld {
  model::ArmModel<double> arm = model::make_panda<double>();
  model::ArmData<double> data{};
  std::unique_ptr<Planner> real = std::make_unique<Planner>(arm);
  std::unique_ptr<CorruptingPlanner> planner = std::make_unique<CorruptingPlanner>(CorruptingPlanner{*real});
  std::unique_ptr<control::CatchingController<CorruptingPlanner, model::ArmModel<double>, model::ArmData<double>>> ctrl =
      std::make_unique<control::CatchingController<CorruptingPlanner, model::ArmModel<double>, model::ArmData<double>>>(
          *planner, arm, data);
};

TEST(Controller, CorruptedPlanIsPlanInvalid) {
  // The first adjustment corrupts the executing plan: the controller stops on that tick with
  // plan_invalid (logged), and every command stays finite.
  const Ball b = make_throw(Eigen::Vector3d(3.0, 0.1, 1.3), Eigen::Vector3d(0.5, 0.0, 0.55), 0.9);
  CorruptingWorld w;
  const RunResult r = run(w, Method::retro_sensitivity, b, 5, false);
  EXPECT_GT(w.planner->adjustments, 0);
  EXPECT_EQ(r.final_state, ControllerState::safe_stop);
  EXPECT_EQ(w.ctrl->fault(), control::FaultReason::plan_invalid);
  ASSERT_TRUE(w.ctrl->events().has_fault());
  EXPECT_EQ(w.ctrl->events().first_fault().fault, control::FaultReason::plan_invalid);
  EXPECT_EQ(r.stats.adjustments, 0u);
}

// A velocity sample that is finite but absurd (1e155 rad/s, a corrupted frame that passes the NaN check)
// makes the computed torque overflow. The velocity and Cartesian-speed reflexes see it first
// (joint_velocity_limit); with them off, the inner law's own check stops with tracking_law_failure.
// Either way the torque sent is the previous one, finite.
TEST(Controller, OverflowingTorqueIsATrackingLawFailure) {
  for (const bool reflexes_on : {true, false}) {
    World w;
    control::ControllerSettings<double> cs;
    cs.command_interface = control::CommandInterface::torque;
    if (!reflexes_on) {
      cs.reflexes.velocity_limit_fraction = 0.0;
      cs.reflexes.tcp_speed_mps = 0.0;
      cs.reflexes.elbow_speed_mps = 0.0;
    }
    ASSERT_TRUE(w.ctrl->configure(cs, {}, {}));
    control::TickInput<double> in;
    control::TickOutput<double> out;
    in.q = cs.q_home;
    for (int k = 0; k < 5; ++k) {
      in.now_s = k * 1e-3;
      in.joint_stamp_s = in.now_s;
      w.ctrl->tick(in, out);
    }
    ASSERT_EQ(out.state, ControllerState::idle);
    const JV before = out.value;
    in.qd(1) = 1e155;
    in.now_s += 1e-3;
    in.joint_stamp_s = in.now_s;
    w.ctrl->tick(in, out);
    EXPECT_EQ(out.state, ControllerState::safe_stop);
    EXPECT_EQ(out.fault, reflexes_on ? control::FaultReason::joint_velocity_limit
                                     : control::FaultReason::tracking_law_failure);
    EXPECT_TRUE(out.request_quick_stop);
    ASSERT_TRUE(all_finite(out.value));
    EXPECT_LE((out.value - before).cwiseAbs().maxCoeff(), cs.limits.dtau_max.maxCoeff() * 1e-3 + 1e-12)
        << "the torque ramps from the previous one at the rate limit";
  }
}

// Settings that fail validate_settings() (a negative period, a negative reflex threshold, a non-finite
// collision threshold) leave the controller in safe_stop with invalid_settings from configure() on; a
// tick then sends a finite hold command and asks for the quick stop.
TEST(Controller, InvalidSettingsAreASafeStop) {
  World w;
  const control::ControllerSettings<double> good;
  std::vector<control::ControllerSettings<double>> bad(3, good);
  bad[0].control_period_s = -1.0;
  bad[1].reflexes.tcp_speed_mps = -1.0;
  bad[2].reflexes.collision_torque_nm(3) = std::numeric_limits<double>::infinity();
  for (const auto& cs : bad) {
    EXPECT_FALSE(w.ctrl->configure(cs, {}, {}));
    EXPECT_EQ(w.ctrl->state(), ControllerState::safe_stop);
    EXPECT_EQ(w.ctrl->fault(), control::FaultReason::invalid_settings);
    control::TickInput<double> in;
    control::TickOutput<double> out;
    in.q = good.q_home;
    w.ctrl->tick(in, out);
    EXPECT_EQ(out.fault, control::FaultReason::invalid_settings);
    EXPECT_TRUE(out.request_quick_stop);
    EXPECT_TRUE(all_finite(out.value));
  }
  EXPECT_TRUE(w.ctrl->configure(good, {}, {}));
  EXPECT_EQ(w.ctrl->state(), ControllerState::idle);
}

// The inner computed-torque law against the model's own inverse dynamics identity: with zero
// tracking error it is exactly rnea(q, qd, qdd_ref) + friction(qd).
TEST(Controller, ComputedTorqueIsInverseDynamicsPlusFriction) {
  auto arm = model::make_panda<double>();
  model::ArmData<double> d;
  control::TrackingGains<double> g;
  const JV q = (JV() << 0.1, -0.5, 0.2, -2.0, 0.1, 1.6, 0.7).finished();
  const JV qd = JV::Constant(0.3);
  const JV qdd = JV::Constant(-1.0);
  JV tau;
  ASSERT_EQ(control::computed_torque(arm, d, g, q, qd, qdd, q, qd, tau), control::TrackingStatus::ok);
  JV ref, f;
  model::rnea(arm, d, q, qd, qdd, ref);
  model::friction_torque(arm, qd, f);
  EXPECT_LT((tau - ref - f).norm(), 1e-12);
  // a position error adds M Kp e
  JV q_ref = q;
  q_ref(0) += 0.01;
  JV tau2;
  control::computed_torque(arm, d, g, q_ref, qd, qdd, q, qd, tau2);
  Mat<double, 7, 7> M;
  model::crba(arm, d, q, M);
  JV e = JV::Zero();
  e(0) = 0.01 * g.kp(0);
  EXPECT_LT((tau2 - tau - M * e).norm(), 1e-9);
  JV bad = q;
  bad(1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(control::computed_torque(arm, d, g, bad, qd, qdd, q, qd, tau), control::TrackingStatus::non_finite_input);
  EXPECT_TRUE(all_finite(tau));
}

}  // namespace
