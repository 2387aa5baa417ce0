// Physics of the CVODE plant against independent references: closed-form ballistics, a fine RK4
// integration written here, the model's energy functions, bisection on closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include <retro/model/arm_data.hpp>
#include <retro/model/dynamics.hpp>
#include <retro/model/kinematics.hpp>
#include <retro/model/panda.hpp>

#include "retro/sim/plant.hpp"
#include "retro/sim/lockstep_runner.hpp"

namespace {

using retro::sim::BallPhase;
using retro::sim::BallThrow;
using retro::sim::DriveMode;
using retro::sim::EventKind;
using retro::sim::JointVector;
using retro::sim::Plant;
using retro::sim::PlantConfig;
using retro::sim::PlantStatus;

const Eigen::Vector3d kG(0.0, 0.0, -9.81);

BallThrow make_throw(const Eigen::Vector3d& p, const Eigen::Vector3d& v, double t0 = 0.0) {
  BallThrow t;
  t.release_time_s = t0;
  t.position_m = p;
  t.velocity_mps = v;
  return t;
}

Eigen::Vector3d parabola(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, double t) {
  return p0 + v0 * t + 0.5 * t * t * kG;
}

// Independent reference: classic RK4 of p'' = g - k |v| v at a fine step.
Eigen::Vector3d rk4_drag(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, double k, double t, double h) {
  auto acc = [&](const Eigen::Vector3d& v) -> Eigen::Vector3d { return kG - k * v.norm() * v; };
  Eigen::Vector3d p = p0, v = v0;
  const long n = std::lround(t / h);
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d a1 = acc(v), p1 = v;
    const Eigen::Vector3d a2 = acc(v + 0.5 * h * a1), p2 = v + 0.5 * h * a1;
    const Eigen::Vector3d a3 = acc(v + 0.5 * h * a2), p3 = v + 0.5 * h * a2;
    const Eigen::Vector3d a4 = acc(v + h * a3), p4 = v + h * a3;
    p += h / 6.0 * (p1 + 2 * p2 + 2 * p3 + p4);
    v += h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4);
  }
  return p;
}

double bisect(const std::function<double(double)>& f, double lo, double hi) {
  EXPECT_GT(f(lo), 0.0);
  EXPECT_LT(f(hi), 0.0);
  for (int i = 0; i < 200 && hi - lo > 1e-13; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

const retro::sim::PlantEvent* find_event(const Plant& p, EventKind k) {
  for (const auto& e : p.events())
    if (e.kind == k) return &e;
  return nullptr;
}

JointVector ready() { return retro::sim::panda_ready_pose(); }

TEST(SimBall, DragFreeFlightMatchesParabolaTo1e9) {
  PlantConfig cfg;
  cfg.ball.drag_coefficient = 0.0;
  cfg.integrator.relative_tolerance = 1e-11;
  cfg.integrator.absolute_tolerance = 1e-12;
  cfg.integrator.absolute_tolerance_velocity = 1e-11;
  Plant plant(cfg);
  ASSERT_EQ(plant.reset(ready(), JointVector::Zero(), JointVector::Zero()), PlantStatus::ok) << plant.message();
  const Eigen::Vector3d p0(3.0, 0.2, 1.2), v0(-4.0, -0.1, 3.0);
  ASSERT_EQ(plant.set_throw(make_throw(p0, v0, 0.05)), PlantStatus::ok);
  double worst = 0.0;
  for (int k = 1; k <= 900; ++k) {
    const double t = 1e-3 * k;
    ASSERT_EQ(plant.advance_to(t), PlantStatus::ok) << plant.message();
    if (t < 0.05) {
      EXPECT_EQ(plant.state().ball_phase, BallPhase::held);
      continue;
    }
    ASSERT_EQ(plant.state().ball_phase, BallPhase::flying) << "t = " << t;
    worst = std::max(worst, (plant.state().ball_position_m - parabola(p0, v0, t - 0.05)).norm());
  }
  EXPECT_LT(worst, 1e-9);
  RecordProperty("worst_error_m", std::to_string(worst));
}

TEST(SimBall, DragFlightMatchesFineRk4To1e6Over2s) {
  PlantConfig cfg;
  cfg.events.floor_height_m = -100.0;  // no landing within 2 s
  cfg.integrator.relative_tolerance = 1e-10;
  cfg.integrator.absolute_tolerance = 1e-12;
  cfg.integrator.absolute_tolerance_velocity = 1e-11;
  Plant plant(cfg);
  ASSERT_EQ(plant.reset(ready(), JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  const Eigen::Vector3d p0(3.0, 0.2, 1.2), v0(-6.0, -0.5, 4.0);
  ASSERT_EQ(plant.set_throw(make_throw(p0, v0)), PlantStatus::ok);
  const double k = cfg.ball.drag_constant_per_m();
  ASSERT_GT(k, 0.0);
  double worst = 0.0;
  for (int i = 1; i <= 20; ++i) {
    const double t = 0.1 * i;
    ASSERT_EQ(plant.advance_to(t), PlantStatus::ok) << plant.message();
    const Eigen::Vector3d ref = rk4_drag(p0, v0, k, t, 1e-4);
    worst = std::max(worst, (plant.state().ball_position_m - ref).norm());
  }
  EXPECT_LT(worst, 1e-6);
  // The drag is not negligible: the drag-free parabola is far off.
  EXPECT_GT((plant.state().ball_position_m - parabola(p0, v0, 2.0)).norm(), 0.1);
}

TEST(SimEvents, FloorContactTimeMatchesBisection) {
  PlantConfig cfg;
  cfg.ball.drag_coefficient = 0.0;
  cfg.events.floor_height_m = 0.1;
  Plant plant(cfg);
  ASSERT_EQ(plant.reset(ready(), JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  const Eigen::Vector3d p0(2.0, -1.0, 1.0), v0(0.5, 0.0, 2.0);
  const double t0 = 0.0123;
  ASSERT_EQ(plant.set_throw(make_throw(p0, v0, t0)), PlantStatus::ok);
  for (int k = 1; k <= 1500; ++k) ASSERT_EQ(plant.advance_to(1e-3 * k), PlantStatus::ok);
  const auto* e = find_event(plant, EventKind::ball_floor);
  ASSERT_NE(e, nullptr);
  const double r = cfg.ball.radius_m;
  const double ref = t0 + bisect([&](double t) { return parabola(p0, v0, t).z() - r - 0.1; }, 0.5, 1.5);
  EXPECT_NEAR(e->time_s, ref, 1e-6);
  EXPECT_EQ(plant.state().ball_phase, BallPhase::landed);
  EXPECT_NEAR(plant.state().ball_position_m.z(), 0.1 + r, 1e-6);
}

TEST(SimEvents, CatchTimeMatchesBisectionAndBallRidesWithTcp) {
  PlantConfig cfg;
  cfg.ball.drag_coefficient = 0.0;
  cfg.events.catch_max_relative_speed_mps = 100.0;
  Plant plant(cfg);
  ASSERT_EQ(plant.reset(ready(), JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  // Independent TCP: the model's forward kinematics.
  auto model = retro::model::make_panda<double>();
  retro::model::ArmData<double> data;
  ASSERT_EQ(retro::model::forward_kinematics(model, data, ready()), retro::model::ModelStatus::ok);
  const Eigen::Vector3d tcp = data.tcp_position;
  const Eigen::Vector3d aim = tcp + Eigen::Vector3d(0.0, 0.01, 0.0);
  const Eigen::Vector3d p0 = tcp + Eigen::Vector3d(2.5, 0.3, 0.4);
  const double tf = 0.6;
  const Eigen::Vector3d v0 = (aim - p0 - 0.5 * tf * tf * kG) / tf;
  ASSERT_EQ(plant.set_throw(make_throw(p0, v0)), PlantStatus::ok);
  for (int k = 1; k <= 700; ++k) ASSERT_EQ(plant.advance_to(1e-3 * k), PlantStatus::ok);
  const auto* e = find_event(plant, EventKind::ball_caught);
  ASSERT_NE(e, nullptr);
  const double rc = cfg.events.catch_radius_m;
  const double ref = bisect([&](double t) { return (parabola(p0, v0, t) - tcp).norm() - rc; }, 0.3, tf);
  EXPECT_NEAR(e->time_s, ref, 1e-6);
  EXPECT_EQ(plant.state().ball_phase, BallPhase::caught);
  EXPECT_NEAR((plant.state().ball_position_m - tcp).norm(), rc, 1e-6);
  EXPECT_NEAR(e->value, (parabola(p0, v0, ref) - parabola(p0, v0, ref - 1e-7)).norm() / 1e-7, 1e-3);
}

// Two events at one instant. The floor is put at the height the ball has when it enters the catch
// sphere (both closed forms on the drag-free parabola), shifted by the ball's descent over floor_after_s.
// Far apart, the earlier event happens and the other never does. The offset at which the outcome
// switches is then bisected to 1e-15 s: there the plant's two root functions cross within CVODE's root
// tolerance (about 100 u (|t| + |h|), 1e-14 s here). Expected for every run: each advance returns ok,
// exactly one of the two events happens, at the closed-form time to 1e-6 s, and the ball ends caught or
// landed accordingly. Not covered here: the cvRcheck2 restart in Plant::advance_to (a root function still
// zero just after a root return). Both ball events re-initialise CVODE, which clears that condition, so
// this test passes with or without the restart.
TEST(SimEvents, CatchAndFloorWithinTheRootToleranceEndInExactlyOneEvent) {
  auto model = retro::model::make_panda<double>();
  retro::model::ArmData<double> data;
  ASSERT_EQ(retro::model::forward_kinematics(model, data, ready()), retro::model::ModelStatus::ok);
  const Eigen::Vector3d tcp = data.tcp_position;
  const Eigen::Vector3d p0 = tcp + Eigen::Vector3d(2.5, 0.3, 0.4);
  const double tf = 0.6;
  const Eigen::Vector3d v0 = (tcp + Eigen::Vector3d(0.0, 0.01, 0.0) - p0 - 0.5 * tf * tf * kG) / tf;
  PlantConfig base;
  base.ball.drag_coefficient = 0.0;
  base.events.catch_max_relative_speed_mps = 100.0;
  const double rc = base.events.catch_radius_m, r = base.ball.radius_m;
  const double t_catch = bisect([&](double t) { return (parabola(p0, v0, t) - tcp).norm() - rc; }, 0.3, tf);
  ASSERT_LT(v0.z() + kG.z() * t_catch, -1.0);  // descending at the catch: a higher floor is met earlier
  int runs = 0;
  // Runs the throw with the floor met floor_after_s after the catch; true when the ball is caught.
  const auto caught_with_floor_after = [&](double floor_after_s) {
    ++runs;
    SCOPED_TRACE(floor_after_s);
    PlantConfig cfg = base;
    cfg.events.floor_height_m = parabola(p0, v0, t_catch + floor_after_s).z() - r;
    Plant plant(cfg);
    EXPECT_EQ(plant.reset(ready(), JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
    EXPECT_EQ(plant.set_throw(make_throw(p0, v0)), PlantStatus::ok);
    for (int k = 1; k <= 700; ++k) {
      const PlantStatus st = plant.advance_to(1e-3 * k);
      EXPECT_EQ(st, PlantStatus::ok) << plant.message();
      if (st != PlantStatus::ok) return false;
    }
    const auto* caught = find_event(plant, EventKind::ball_caught);
    const auto* landed = find_event(plant, EventKind::ball_floor);
    EXPECT_NE((caught == nullptr), (landed == nullptr)) << "exactly one of the two events";
    if (caught == nullptr && landed == nullptr) return false;
    EXPECT_NEAR((caught ? caught : landed)->time_s, t_catch + (caught ? 0.0 : std::min(floor_after_s, 0.0)), 1e-6);
    EXPECT_EQ(plant.state().ball_phase, caught ? BallPhase::caught : BallPhase::landed);
    return caught != nullptr;
  };
  double lo = -1e-4, hi = 1e-4;  // floor first: landed; catch first: caught
  ASSERT_FALSE(caught_with_floor_after(lo));
  ASSERT_TRUE(caught_with_floor_after(hi));
  while (hi - lo > 1e-15) {
    const double mid = 0.5 * (lo + hi);
    (caught_with_floor_after(mid) ? hi : lo) = mid;
  }
  std::printf("outcome switches %.3e s after the closed-form catch time, bracket %.1e s, %d runs\n", 0.5 * (lo + hi),
              hi - lo, runs);
  EXPECT_LT(std::abs(lo), 1e-6);  // the switch is where the two closed forms meet, to the integration error
}

TEST(SimEvents, FastBallIsNotCaught) {
  PlantConfig cfg;
  cfg.ball.drag_coefficient = 0.0;
  cfg.events.catch_max_relative_speed_mps = 1.0;
  Plant plant(cfg);
  ASSERT_EQ(plant.reset(ready(), JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  const Eigen::Vector3d tcp = plant.tcp_position(ready());
  const Eigen::Vector3d p0 = tcp + Eigen::Vector3d(2.0, 0.0, 0.0);
  const double tf = 0.5;
  const Eigen::Vector3d v0 = (tcp - p0 - 0.5 * tf * tf * kG) / tf;
  ASSERT_EQ(plant.set_throw(make_throw(p0, v0)), PlantStatus::ok);
  ASSERT_EQ(plant.advance_to(0.6), PlantStatus::ok);
  EXPECT_NE(find_event(plant, EventKind::ball_catch_too_fast), nullptr);
  EXPECT_EQ(find_event(plant, EventKind::ball_caught), nullptr);
  EXPECT_EQ(plant.state().ball_phase, BallPhase::flying);
}

double total_energy(const JointVector& q, const JointVector& qd) {
  static const auto model = retro::model::make_panda<double>();
  retro::model::ArmData<double> data;
  double ke = 0.0, pe = 0.0;
  EXPECT_EQ(retro::model::kinetic_energy(model, data, q, qd, ke), retro::model::ModelStatus::ok);
  EXPECT_EQ(retro::model::potential_energy(model, data, q, pe), retro::model::ModelStatus::ok);
  return ke + pe;
}

TEST(SimArmPlant, ZeroTorqueFrictionlessArmConservesEnergyOver5s) {
  PlantConfig cfg;
  cfg.actuator.friction_enabled = false;
  cfg.integrator.relative_tolerance = 1e-11;
  cfg.integrator.absolute_tolerance = 1e-12;
  cfg.integrator.absolute_tolerance_velocity = 1e-11;
  Plant plant(cfg);
  JointVector q0 = ready();
  q0(1) = 0.3;  // lean forward so that gravity swings the arm
  q0(3) = -1.5;
  ASSERT_EQ(plant.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  ASSERT_EQ(plant.set_drive_mode(DriveMode::torque), PlantStatus::ok);
  ASSERT_EQ(plant.set_command(JointVector::Zero()), PlantStatus::ok);
  const double e0 = total_energy(q0, JointVector::Zero());
  double worst = 0.0, max_speed = 0.0;
  for (int k = 1; k <= 5000; ++k) {
    ASSERT_EQ(plant.advance_to(1e-3 * k), PlantStatus::ok) << plant.message();
    if (k % 10 == 0) {
      const auto& s = plant.state();
      worst = std::max(worst, std::abs(total_energy(s.q, s.qd) - e0));
      max_speed = std::max(max_speed, s.qd.norm());
    }
  }
  EXPECT_GT(max_speed, 1.0);  // it really moved
  EXPECT_LT(worst / std::abs(e0), 1e-6) << "E0 = " << e0 << " J, worst drift " << worst << " J";
}

TEST(SimArmPlant, GravityCompensationHoldsWithin1e9Rad) {
  Plant plant;  // friction on, default tolerances
  const JointVector q0 = ready();
  const JointVector g = plant.gravity_torque(q0);
  ASSERT_EQ(plant.reset(q0, JointVector::Zero(), g), PlantStatus::ok);
  ASSERT_EQ(plant.set_drive_mode(DriveMode::torque), PlantStatus::ok);
  ASSERT_EQ(plant.set_command(g), PlantStatus::ok);
  double worst = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    ASSERT_EQ(plant.advance_to(1e-3 * k), PlantStatus::ok);
    worst = std::max(worst, (plant.state().q - q0).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-9);
  // Control: without the compensation the arm falls.
  ASSERT_EQ(plant.set_command(JointVector::Zero()), PlantStatus::ok);
  ASSERT_EQ(plant.advance_to(2.3), PlantStatus::ok);
  EXPECT_GT((plant.state().q - q0).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(SimArmPlant, TorqueIsSaturatedAndLagged) {
  PlantConfig cfg;
  Plant plant(cfg);
  const JointVector q0 = ready();
  ASSERT_EQ(plant.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  ASSERT_EQ(plant.set_drive_mode(DriveMode::torque), PlantStatus::ok);
  JointVector big = JointVector::Constant(500.0);
  ASSERT_EQ(plant.set_command(big), PlantStatus::ok);
  const double lag = cfg.actuator.torque_lag_s;
  ASSERT_EQ(plant.advance_to(lag), PlantStatus::ok);
  const JointVector tmax = plant.torque_max();
  for (int j = 0; j < 7; ++j) {
    // First-order lag from 0: tau(T) = tau_max (1 - e^-1).
    EXPECT_NEAR(plant.state().tau_act(j), tmax(j) * (1.0 - std::exp(-1.0)), 1e-3 * tmax(j)) << j;
  }
  ASSERT_EQ(plant.advance_to(0.01), PlantStatus::ok);
  EXPECT_LE((plant.state().tau_act - tmax).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(SimArmPlant, PositionModeDriveLoopTracksAStep) {
  Plant plant;
  const JointVector q0 = ready();
  ASSERT_EQ(plant.reset(q0, JointVector::Zero(), plant.gravity_torque(q0)), PlantStatus::ok);
  ASSERT_EQ(plant.set_drive_mode(DriveMode::position), PlantStatus::ok);
  JointVector target = q0;
  target(0) += 0.05;
  target(3) += 0.05;
  for (int k = 1; k <= 1000; ++k) {
    ASSERT_EQ(plant.set_command(target), PlantStatus::ok);
    ASSERT_EQ(plant.advance_to(1e-3 * k), PlantStatus::ok) << plant.message();
  }
  // Gravity feed-forward + PD: settles near the target (friction leaves a small offset).
  EXPECT_LT((plant.state().q - target).cwiseAbs().maxCoeff(), 5e-3);
  EXPECT_LT(plant.state().qd.cwiseAbs().maxCoeff(), 1e-2);
}

TEST(SimArmPlant, AnalyticJacobianAgreesWithDifferenceQuotient) {
  auto run = [](retro::sim::JacobianKind kind, retro::sim::PlantStats& stats) {
    PlantConfig cfg;
    cfg.integrator.jacobian = kind;
    cfg.integrator.relative_tolerance = 1e-9;
    cfg.integrator.absolute_tolerance = 1e-11;
    cfg.integrator.absolute_tolerance_velocity = 1e-9;
    Plant plant(cfg);
    JointVector q0 = ready();
    q0(1) = 0.2;
    EXPECT_EQ(plant.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
    EXPECT_EQ(plant.set_drive_mode(DriveMode::torque), PlantStatus::ok);
    EXPECT_EQ(plant.set_throw(make_throw({3, 0, 1.2}, {-4, 0, 3})), PlantStatus::ok);
    for (int k = 1; k <= 500; ++k) EXPECT_EQ(plant.advance_to(1e-3 * k), PlantStatus::ok);
    stats = plant.stats();
    return plant.state();
  };
  retro::sim::PlantStats s1, s2;
  const auto a = run(retro::sim::JacobianKind::difference_quotient, s1);
  const auto b = run(retro::sim::JacobianKind::analytic, s2);
  EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((a.ball_position_m - b.ball_position_m).norm(), 1e-6);
  EXPECT_GT(s2.jacobian_evaluations, 0);
}

TEST(SimFailures, CvodeTooMuchWorkSurfacesAsStatusAndStopsThePlant) {
  PlantConfig cfg;
  cfg.integrator.max_steps_per_call = 2;
  cfg.integrator.relative_tolerance = 1e-12;
  cfg.integrator.absolute_tolerance = 1e-14;
  Plant plant(cfg);
  JointVector q0 = ready();
  q0(1) = 0.5;
  ASSERT_EQ(plant.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  ASSERT_EQ(plant.set_drive_mode(DriveMode::torque), PlantStatus::ok);
  PlantStatus st = PlantStatus::ok;
  for (int k = 1; k <= 100 && st == PlantStatus::ok; ++k) st = plant.advance_to(1e-2 * k);
  EXPECT_EQ(st, PlantStatus::too_much_work);
  EXPECT_NE(plant.message().find("too much work"), std::string::npos) << plant.message();
  EXPECT_NE(plant.message().find("CV_TOO_MUCH_WORK"), std::string::npos) << plant.message();
  EXPECT_EQ(plant.advance_to(plant.time_s() + 1.0), PlantStatus::failed);
  EXPECT_TRUE(plant.state().q.allFinite());
  // reset() recovers.
  EXPECT_EQ(plant.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
}

TEST(SimFailures, BadInputIsRejectedWithoutChangingState) {
  Plant plant;
  const JointVector q0 = ready();
  EXPECT_EQ(plant.advance_to(1.0), PlantStatus::not_initialized);
  JointVector nan = q0;
  nan(2) = std::nan("");
  EXPECT_EQ(plant.reset(nan, JointVector::Zero(), JointVector::Zero()), PlantStatus::invalid_argument);
  ASSERT_EQ(plant.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::ok);
  ASSERT_EQ(plant.set_drive_mode(DriveMode::torque), PlantStatus::ok);
  EXPECT_EQ(plant.set_command(nan), PlantStatus::invalid_argument);
  EXPECT_EQ(plant.state().tau_demand, JointVector::Zero());
  ASSERT_EQ(plant.advance_to(0.5), PlantStatus::ok);
  EXPECT_EQ(plant.advance_to(0.4), PlantStatus::invalid_argument);
  BallThrow t;
  t.release_time_s = 0.1;  // in the past
  EXPECT_EQ(plant.set_throw(t), PlantStatus::invalid_argument);
  PlantConfig bad;
  bad.ball.mass_kg = -1.0;
  Plant p2(bad);
  EXPECT_EQ(p2.reset(q0, JointVector::Zero(), JointVector::Zero()), PlantStatus::invalid_argument);
  EXPECT_NE(p2.message().find("ball.mass_kg"), std::string::npos);
}

}  // namespace
