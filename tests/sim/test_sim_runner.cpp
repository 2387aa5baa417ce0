// Sensors, the HAL contract of the simulated arm, the lockstep runner, determinism, throws and scenario
// files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "retro/sim/ball_throw.hpp"
#include "retro/sim/lockstep_runner.hpp"
#include "retro/sim/scenario.hpp"
#include "retro/sim/sim_random.hpp"
#include "retro_test/bit_hash.hpp"

namespace {

namespace hal = retro::hal;
using retro::sim::BallThrow;
using retro::sim::JointVector;
using retro::sim::LockstepRunner;
using retro::sim::RunOptions;
using retro::sim::RunStatus;
using retro::sim::SimConfig;

const Eigen::Vector3d kG(0.0, 0.0, -9.81);

// A minimal task: enable torque mode, hold q_ref with gravity compensation + PD on the encoders, and
// keep every ball observation it reads.
class HoldTask final : public hal::PeriodicTask {
 public:
  HoldTask(LockstepRunner& r, JointVector q_ref, bool enable_arm = true)
      : runner_(r), q_ref_(std::move(q_ref)), enable_arm_(enable_arm) {}
  hal::TickOutcome tick(hal::Nanoseconds now) noexcept override {
    hal::Arm& arm = runner_.arm();
    if (enable_arm_ && arm.state() == hal::ArmState::disabled) (void)arm.enable(hal::ControlMode::torque);
    hal::JointState js;
    last_read = arm.read(js);
    if (arm.state() == hal::ArmState::enabled) {
      hal::ArmCommand c;
      c.mode = hal::ControlMode::torque;
      c.stamp = now;
      const JointVector kp = (JointVector() << 300, 300, 300, 300, 100, 50, 20).finished();
      const JointVector kd = (JointVector() << 30, 30, 30, 30, 10, 5, 2).finished();
      c.value = runner_.plant().gravity_torque(js.q) + kp.cwiseProduct(q_ref_ - js.q) - kd.cwiseProduct(js.qd);
      last_write = arm.write(c);
    }
    hal::BallObservation buf[16];
    std::size_t n = 0;
    if (runner_.ball_sensor().read(buf, 16, n) == hal::Status::ok)
      for (std::size_t i = 0; i < n; ++i) seen.push_back({now, buf[i]});
    ++ticks;
    return hal::TickOutcome::running;
  }
  void on_abort() noexcept override { aborted = true; }

  struct Seen {
    hal::Nanoseconds tick;
    hal::BallObservation obs;
  };
  std::vector<Seen> seen;
  int ticks = 0;
  bool aborted = false;
  hal::Status last_read = hal::Status::ok, last_write = hal::Status::ok;

 private:
  LockstepRunner& runner_;
  JointVector q_ref_;
  bool enable_arm_;
};

BallThrow lob() {
  BallThrow t;
  t.release_time_s = 0.02;
  t.position_m = {3.0, 0.3, 1.2};
  t.velocity_mps = {-4.5, -0.3, 2.5};
  return t;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::uint64_t run_and_hash(std::uint64_t seed, const std::string& path) {
  LockstepRunner runner;
  EXPECT_EQ(runner.reset(retro::sim::panda_ready_pose(), lob(), seed), "");
  HoldTask task(runner, retro::sim::panda_ready_pose());
  RunOptions o;
  o.duration_s = 0.4;
  o.trace_path = path;
  o.controller_state = [&] { return retro::sim::ControllerState{task.ticks % 3, "holding"}; };
  const auto r = runner.run(task, o);
  EXPECT_EQ(r.status, RunStatus::time_limit) << r.message;
  const std::string text = read_file(path);
  EXPECT_GT(text.size(), 1000u);
  return retro::test::hash_bytes(text.data(), text.size());
}

TEST(SimRunner, SameSeedSameTraceBitForBitDifferentSeedsDiffer) {
  const std::uint64_t a = run_and_hash(7, "trace_a.csv");
  const std::uint64_t b = run_and_hash(7, "trace_b.csv");
  const std::uint64_t c = run_and_hash(8, "trace_c.csv");
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // The trace has a header and one row per tick (0.4 s at 1 kHz: ticks 0..400).
  const std::string text = read_file("trace_a.csv");
  EXPECT_EQ(text.rfind("t_s,q0,", 0), 0u);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 401);
  EXPECT_NE(text.find(",holding\n"), std::string::npos);
}

TEST(SimRunner, CameraFramesAreExactAtTheirStampAndArriveAfterTheLatency) {
  SimConfig cfg;
  cfg.plant.ball.drag_coefficient = 0.0;
  cfg.plant.integrator.relative_tolerance = 1e-11;
  cfg.plant.integrator.absolute_tolerance = 1e-12;
  cfg.plant.integrator.absolute_tolerance_velocity = 1e-11;
  cfg.camera.noise_std_m = 0.0;
  cfg.camera.dropout_probability = 0.0;
  cfg.camera.outlier_probability = 0.0;
  cfg.camera.rate_hz = 120.0;
  cfg.camera.latency_s = 0.0155;
  LockstepRunner runner(cfg);
  const BallThrow t = lob();
  ASSERT_EQ(runner.reset(retro::sim::panda_ready_pose(), t), "");
  HoldTask task(runner, retro::sim::panda_ready_pose(), /*enable_arm=*/false);  // braked: cheap at 1e-11
  RunOptions o;
  o.duration_s = 0.5;
  ASSERT_TRUE(runner.run(task, o).ok());
  ASSERT_GT(task.seen.size(), 50u);
  int valid = 0;
  for (std::size_t i = 0; i < task.seen.size(); ++i) {
    const auto& s = task.seen[i];
    EXPECT_EQ(s.obs.sequence, i);  // no dropouts configured
    EXPECT_EQ(s.obs.stamp, hal::from_seconds(static_cast<double>(i) / 120.0));
    const hal::Nanoseconds arrival = s.obs.stamp + hal::from_seconds(0.0155);
    EXPECT_GE(s.tick, arrival);
    EXPECT_LT(s.tick - 1'000'000, arrival);  // read in the first tick after it arrived
    const double ts = hal::to_seconds(s.obs.stamp);
    if (ts < t.release_time_s) {
      EXPECT_FALSE(s.obs.valid);
      continue;
    }
    ASSERT_TRUE(s.obs.valid);
    ++valid;
    const double dt = ts - t.release_time_s;
    const Eigen::Vector3d ref = t.position_m + t.velocity_mps * dt + 0.5 * dt * dt * kG;
    EXPECT_LT((s.obs.position_m - ref).norm(), 1e-9) << "frame " << i;
  }
  EXPECT_GT(valid, 40);
}

TEST(SimRunner, CameraNoiseDropoutAndOutlierRatesMatchTheConfiguration) {
  SimConfig cfg;
  cfg.camera.noise_std_m = 0.01;
  cfg.camera.dropout_probability = 0.3;
  cfg.camera.outlier_probability = 0.0;
  cfg.camera.rate_hz = 100.0;
  cfg.camera.latency_s = 0.0;
  cfg.plant.events.floor_height_m = -1000.0;  // keep the ball flying
  LockstepRunner runner(cfg);
  BallThrow t = lob();
  t.release_time_s = 0.0;
  ASSERT_EQ(runner.reset(retro::sim::panda_ready_pose(), t), "");
  // Capture frames directly (no task) over 20 s of flight and compare with the plant's truth.
  auto& cam = runner.sim_ball_sensor();
  std::vector<hal::BallObservation> obs;
  std::vector<Eigen::Vector3d> truth;
  double sum2 = 0.0;
  int n = 0;
  for (int k = 1; k <= 2000; ++k) {
    ASSERT_EQ(runner.advance_world_to(hal::Nanoseconds{k} * 10'000'000), hal::Status::ok);
    cam.deliver(runner.clock().now());
    hal::BallObservation buf[8];
    std::size_t m = 0;
    if (cam.read(buf, 8, m) == hal::Status::ok) {
      for (std::size_t i = 0; i < m; ++i) {
        obs.push_back(buf[i]);
        if (buf[i].stamp == runner.clock().now()) {
          const Eigen::Vector3d e = buf[i].position_m - runner.plant().state().ball_position_m;
          sum2 += e.squaredNorm();
          n += 3;
        }
      }
    }
  }
  const double kept = static_cast<double>(obs.size()) / static_cast<double>(obs.back().sequence + 1);
  EXPECT_NEAR(kept, 0.7, 0.04);
  // Sequence numbers increase; gaps are the dropouts.
  for (std::size_t i = 1; i < obs.size(); ++i) EXPECT_GT(obs[i].sequence, obs[i - 1].sequence);
  ASSERT_GT(n, 1000);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.01, 0.001);
}

TEST(SimRunner, SimulatedArmFollowsTheHalContract) {
  LockstepRunner runner;
  ASSERT_EQ(runner.reset(retro::sim::panda_ready_pose()), "");
  hal::Arm& arm = runner.arm();
  hal::JointState js;
  EXPECT_EQ(arm.read(js), hal::Status::stale);  // nothing sampled yet
  hal::ArmCommand c;
  c.mode = hal::ControlMode::torque;
  EXPECT_EQ(arm.write(c), hal::Status::not_ready);
  EXPECT_EQ(arm.state(), hal::ArmState::disabled);
  EXPECT_EQ(arm.enable(hal::ControlMode::torque), hal::Status::ok);
  EXPECT_EQ(arm.state(), hal::ArmState::enabling);
  runner.sim_arm().sample(0);
  EXPECT_EQ(arm.state(), hal::ArmState::enabled);
  EXPECT_EQ(arm.read(js), hal::Status::ok);
  EXPECT_TRUE(js.flags[0] & hal::joint_flag::enabled);
  // Encoder resolution: q is a multiple of 2 pi / counts.
  const double res = 2.0 * M_PI / runner.sim_arm().config().encoder_counts_per_rev;
  for (int j = 0; j < 7; ++j) EXPECT_NEAR(std::remainder(js.q(j), res), 0.0, 1e-12);
  EXPECT_LE((js.q - retro::sim::panda_ready_pose()).cwiseAbs().maxCoeff(), res / 2 + 1e-15);
  c.value(3) = std::nan("");
  EXPECT_EQ(arm.write(c), hal::Status::invalid_argument);
  c.value.setZero();
  c.mode = hal::ControlMode::position;
  EXPECT_EQ(arm.write(c), hal::Status::invalid_argument);  // not the enabled mode
  c.mode = hal::ControlMode::torque;
  c.value = runner.plant().gravity_torque(js.q);
  EXPECT_EQ(arm.write(c), hal::Status::ok);
  EXPECT_EQ(arm.info().backend_adds_gravity, false);
  // Quick stop: decelerates, then holds.
  c.value.setZero();
  ASSERT_EQ(arm.write(c), hal::Status::ok);
  ASSERT_EQ(runner.advance_world_to(200'000'000), hal::Status::ok);  // falls for 0.2 s
  EXPECT_EQ(arm.quick_stop(), hal::Status::ok);
  EXPECT_EQ(arm.quick_stop(), hal::Status::ok);  // idempotent
  EXPECT_EQ(arm.state(), hal::ArmState::quick_stopping);
  for (int k = 1; k <= 2000 && arm.state() != hal::ArmState::quick_stopped; ++k) {
    ASSERT_EQ(runner.advance_world_to(200'000'000 + k * 1'000'000), hal::Status::ok);
    runner.sim_arm().sample(runner.clock().now());
  }
  EXPECT_EQ(arm.state(), hal::ArmState::quick_stopped);
  EXPECT_EQ(arm.write(c), hal::Status::not_ready);
  EXPECT_EQ(arm.disable(), hal::Status::ok);
  EXPECT_EQ(arm.state(), hal::ArmState::disabled);
}

TEST(SimRunner, StopsOnTheCatchEvent) {
  LockstepRunner runner;
  const JointVector q0 = retro::sim::panda_ready_pose();
  BallThrow drop;  // dropped 0.1 m above the TCP: arrives at ~1.2 m/s, slow enough to be caught
  drop.release_time_s = 0.05;
  drop.position_m = runner.plant().tcp_position(q0) + Eigen::Vector3d(0, 0, 0.1);
  drop.velocity_mps.setZero();
  ASSERT_EQ(runner.reset(q0, drop), "");
  HoldTask task(runner, q0);
  const auto r = runner.run(task, {});
  EXPECT_EQ(r.status, RunStatus::ball_caught) << r.message;
  EXPECT_TRUE(r.caught);
  // Free fall through 0.1 - 0.04 m: t = sqrt(2 * 0.06 / 9.81).
  EXPECT_NEAR(r.events.back().time_s, 0.05 + std::sqrt(2 * 0.06 / 9.81), 2e-3);  // the arm sags a little
  EXPECT_LT(r.end_time_s, 0.2);
}

TEST(SimRunner, PlantFailureStopsTheRunWithAClearMessage) {
  SimConfig cfg;
  cfg.plant.integrator.max_steps_per_call = 1;
  cfg.plant.integrator.relative_tolerance = 1e-13;
  cfg.plant.integrator.absolute_tolerance = 1e-15;
  LockstepRunner runner(cfg);
  JointVector q0 = retro::sim::panda_ready_pose();
  q0(1) = 0.6;
  ASSERT_EQ(runner.reset(q0, lob()), "");
  HoldTask task(runner, retro::sim::panda_ready_pose());
  const auto r = runner.run(task, {});
  EXPECT_EQ(r.status, RunStatus::plant_failure);
  EXPECT_EQ(r.plant_status, retro::sim::PlantStatus::too_much_work);
  EXPECT_NE(r.message.find("CVODE failed"), std::string::npos) << r.message;
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(task.aborted);
  EXPECT_EQ(runner.arm().state(), hal::ArmState::fault);
}

TEST(SimRunner, LockstepClockNeverGoesBackwards) {
  LockstepRunner runner;
  ASSERT_EQ(runner.reset(retro::sim::panda_ready_pose()), "");
  hal::Clock& clock = runner.clock();
  EXPECT_EQ(clock.now(), 0);
  EXPECT_EQ(clock.sleep_until(5'000'000), hal::Status::ok);
  EXPECT_EQ(clock.now(), 5'000'000);
  EXPECT_NEAR(runner.plant().time_s(), 0.005, 1e-15);  // the world moved with it
  EXPECT_EQ(clock.sleep_until(1'000'000), hal::Status::overrun);
  EXPECT_EQ(clock.now(), 5'000'000);
}

TEST(SimThrows, GeneratedThrowsReachTheirAimPointInTheCvodePlant) {
  const retro::sim::ThrowDistribution d;
  ASSERT_EQ(retro::sim::validate_distribution(d), "");
  retro::sim::SimRandom rng(42);
  retro::sim::PlantConfig pc;
  pc.events.floor_height_m = -10.0;
  pc.integrator.relative_tolerance = 1e-9;  // a test of the generator, not of the integrator
  pc.integrator.absolute_tolerance = 1e-11;
  pc.integrator.absolute_tolerance_velocity = 1e-9;
  for (int i = 0; i < 5; ++i) {
    const BallThrow t = retro::sim::sample_throw(d, pc.ball, rng);
    EXPECT_TRUE((t.position_m.array() >= d.release_min_m.array()).all());
    EXPECT_TRUE((t.position_m.array() <= d.release_max_m.array()).all());
    EXPECT_TRUE((t.target_m.array() >= d.target_min_m.array()).all());
    EXPECT_TRUE((t.target_m.array() <= d.target_max_m.array()).all());
    EXPECT_GE(t.flight_time_s, d.flight_time_min_s);
    EXPECT_LE(t.flight_time_s, d.flight_time_max_s);
    // Independent check: fly it in the CVODE plant (the arm out of the way).
    retro::sim::Plant plant(pc);
    JointVector q_away = retro::sim::panda_ready_pose();
    q_away(0) = 2.5;
    ASSERT_EQ(plant.reset(q_away, JointVector::Zero(), JointVector::Zero()), retro::sim::PlantStatus::ok);
    ASSERT_EQ(plant.set_throw(t), retro::sim::PlantStatus::ok);
    ASSERT_EQ(plant.advance_to(t.release_time_s + t.flight_time_s), retro::sim::PlantStatus::ok);
    EXPECT_LT((plant.state().ball_position_m - t.target_m).norm(), 1e-5) << "throw " << i;
  }
}

TEST(SimScenario, SaveLoadRoundTripIsExact) {
  const auto s = retro::sim::make_random_scenario({}, 99, 4);
  ASSERT_EQ(s.throws.size(), 4u);
  ASSERT_EQ(retro::sim::save_scenario("scenario_roundtrip.yaml", s), "");
  retro::sim::Scenario l;
  ASSERT_EQ(retro::sim::load_scenario("scenario_roundtrip.yaml", l), "");
  EXPECT_EQ(l.seed, 99u);
  EXPECT_EQ(l.name, s.name);
  ASSERT_EQ(l.throws.size(), 4u);
  retro::test::BitHash ha, hb;
  for (std::size_t i = 0; i < 4; ++i) {
    ha.add(s.throws[i].position_m);
    ha.add(s.throws[i].velocity_mps);
    ha.add(s.throws[i].release_time_s);
    hb.add(l.throws[i].position_m);
    hb.add(l.throws[i].velocity_mps);
    hb.add(l.throws[i].release_time_s);
  }
  EXPECT_EQ(ha.value(), hb.value());
  EXPECT_EQ(l.initial_q, s.initial_q);
  EXPECT_EQ(l.camera.rate_hz, s.camera.rate_hz);
  // Same generator seed, same throws; a different seed, different throws.
  EXPECT_EQ(retro::sim::make_random_scenario({}, 99, 4).throws[3].velocity_mps, s.throws[3].velocity_mps);
  EXPECT_NE(retro::sim::make_random_scenario({}, 100, 4).throws[3].velocity_mps, s.throws[3].velocity_mps);
}

std::string parse_error(const std::string& text) {
  retro::sim::Scenario s;
  return retro::sim::parse_scenario(text, "bad.yaml", s);
}

TEST(SimScenario, MalformedFilesGiveFileLineAndField) {
  const std::string head = "format: retro-scenario/1\nseed: 3\n";
  std::string e = parse_error(head + "throws:\n  - position_m: [3, 0, 1]\n    velocity_mps: [-4, 0]\n");
  EXPECT_NE(e.find("bad.yaml:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("throws[0].velocity_mps"), std::string::npos) << e;
  EXPECT_NE(e.find("sequence of 3 numbers"), std::string::npos) << e;

  e = parse_error(head +
                  "throws:\n  - position_m: [3, 0, 1]\n    velocity_mps: [-4, 0, 1]\n"
                  "  - position_m: [3, 0, abc]\n    velocity_mps: [-4, 0, 1]\n");
  EXPECT_NE(e.find("bad.yaml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("throws[1].position_m[2]"), std::string::npos) << e;
  EXPECT_NE(e.find("'abc'"), std::string::npos) << e;

  e = parse_error(head + "sede: 4\nthrows: []\n");
  EXPECT_NE(e.find("bad.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("sede: unknown field"), std::string::npos) << e;

  e = parse_error(head + "camera:\n  dropout_probability: 1.5\nthrows:\n  - {position_m: [1,1,1], velocity_mps: [0,0,0]}\n");
  EXPECT_NE(e.find("bad.yaml:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("camera.dropout_probability: must be in [0, 1]"), std::string::npos) << e;

  e = parse_error(head + "throws:\n  - position_m: [1, 2\n");
  EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("YAML syntax"), std::string::npos) << e;

  e = parse_error("seed: 3\nthrows:\n  - {position_m: [1,1,1], velocity_mps: [0,0,0]}\n");
  EXPECT_NE(e.find("format: missing"), std::string::npos) << e;

  e = parse_error(head + "throws:\n  - position_m: [1,1,1]\n");
  EXPECT_NE(e.find("throws[0].velocity_mps: missing"), std::string::npos) << e;

  retro::sim::Scenario s;
  e = retro::sim::load_scenario("does/not/exist.yaml", s);
  EXPECT_NE(e.find("does/not/exist.yaml: cannot open"), std::string::npos) << e;
}

}  // namespace
