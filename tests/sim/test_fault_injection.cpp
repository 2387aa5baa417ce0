// The fault campaign on the plant: the catching controller runs the default throw through the lockstep
// runner (CVODE arm and ball, simulated joint sensors and camera), and one fault is injected behind the
// HAL contracts (retro/sim/fault_injection.hpp) while the plan is executing. Each case asserts the
// documented reaction (docs/faults.md): which safe behaviour, within which time, with the fault in the
// controller's event log, no non-finite command ever leaving the controller, and for a stop the arm
// standing still (SimArm quick_stopped) within the stated time. It prints the measured figures that
// docs/faults.md lists (`build/tests/sim/sim_fault_test`).
//
// The bus faults (EMCY/statusword drive fault, heartbeat loss, bus-off, missed SYNC, wrong-length PDO,
// unknown COB-ID flood) are injected on the CAN bus in tests/can (CanopenMasterSafety.*, SocketCan.*).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/hal/controller_task.hpp"
#include "retro/model/panda.hpp"
#include "retro/sim/fault_injection.hpp"
#include "retro/sim/lockstep_runner.hpp"
#include "retro_test/bit_hash.hpp"

namespace {

using namespace retro;
using control::ControllerState;
using control::FaultReason;
using sim::FaultKind;
using sim::FaultWindow;
constexpr int kT = 50;
using Planner = control::DdpCatchPlanner<double, kT>;
using Controller = control::CatchingController<Planner, model::ArmModel<double>, model::ArmData<double>>;

// Records, per tick, what left the controller (finite?) and when the state changed; forwards to the task.
class Probe final : public hal::PeriodicTask {
 public:
  Probe(hal::PeriodicTask& inner, const Controller& c, const hal::ControllerTask<Controller>& task)
      : inner_(inner), c_(c), task_(task) {}
  hal::TickOutcome tick(hal::Nanoseconds now) noexcept override {
    const hal::TickOutcome o = inner_.tick(now);
    if (task_.ticks() > 0 && !task_.last_output().value.allFinite()) non_finite_commands_++;
    // The command stream: what went to the arm this tick (value and interface) and the state.
    commands_.add(task_.last_output().value);
    commands_.add(static_cast<int>(task_.last_output().state));
    if (c_.state() == ControllerState::safe_stop && safe_stop_s_ < 0) safe_stop_s_ = hal::to_seconds(now);
    last_s_ = hal::to_seconds(now);
    return o;
  }
  void on_abort() noexcept override { inner_.on_abort(); }
  int non_finite_commands_ = 0;
  retro::test::BitHash commands_;
  double safe_stop_s_ = -1;
  double last_s_ = 0;

 private:
  hal::PeriodicTask& inner_;
  const Controller& c_;
  const hal::ControllerTask<Controller>& task_;
};

struct Outcome {
  bool caught = false;
  ControllerState final_state = ControllerState::idle;
  FaultReason fault = FaultReason::none;
  bool fault_logged = false;
  double fault_logged_s = -1;
  double safe_stop_s = -1;        // tick time the controller entered safe_stop (-1: never)
  double standstill_s = -1;       // time the simulated arm reported quick_stopped (-1: never within 1 s)
  double max_speed_after = 0;     // rad/s, largest joint speed between the fault and the standstill
  std::uint64_t injections = 0;
  std::uint64_t quick_stops = 0;
  int non_finite_commands = 0;
  double plan_start_s = -1;       // when executing began (the fault windows are placed after it)
  std::uint64_t command_hash = 0; // BitHash of the command stream (every tick's value and state)
  control::ReflexPeaks<double> peaks{};  // what the reflexes measured over the run
};

struct Campaign {
  model::ArmModel<double> arm = model::make_panda<double>();
  model::ArmData<double> data{};
  std::unique_ptr<Planner> planner = std::make_unique<Planner>(arm);
  std::unique_ptr<Controller> ctrl = std::make_unique<Controller>(*planner, arm, data);
  std::unique_ptr<sim::LockstepRunner> runner;
  explicit Campaign(const sim::SimConfig& sc = {}) : runner(std::make_unique<sim::LockstepRunner>(sc)) {}

  Outcome run(const FaultWindow& w, const control::PlannerSettings<double>& ps = {},
              const control::ControllerSettings<double>& cs = {}) {
    Outcome r;
    planner->configure(ps);
    belief::BallTrackerModel<double> tm;
    tm.ball = sim::belief_ball_params(runner->config().plant.ball);
    EXPECT_TRUE(ctrl->configure(cs, control::InterceptSettings<double>{}, tm));
    EXPECT_EQ(runner->reset(cs.q_home, sim::reference_catch_throw(), 1), "");  // seed 1: `retro sim`'s default run
    sim::FaultyArm arm_f(runner->arm(), w);
    sim::FaultyBallSensor cam_f(runner->ball_sensor(), runner->clock(), w);
    hal::ControllerTask<Controller> task(*ctrl, arm_f, cam_f, runner->clock());
    sim::OverrunTask overrun(task, w);
    sim::PlantDisturbance disturbance(overrun, runner->plant(), w);
    Probe probe(disturbance, *ctrl, task);
    sim::RunOptions opt;
    opt.duration_s = 2.5;
    opt.stop_on_catch = false;
    const sim::RunResult rr = runner->run(probe, opt);
    r.caught = rr.caught;
    r.final_state = ctrl->state();
    r.fault = ctrl->fault();
    r.fault_logged = ctrl->events().has_fault();
    if (r.fault_logged) r.fault_logged_s = ctrl->events().first_fault().t_s;
    for (int i = 0; i < ctrl->events().size(); ++i) {
      const auto& e = ctrl->events().at(i);
      if (e.to == ControllerState::executing && r.plan_start_s < 0) r.plan_start_s = e.t_s;
    }
    r.safe_stop_s = probe.safe_stop_s_;
    r.non_finite_commands = probe.non_finite_commands_;
    r.command_hash = probe.commands_.value();
    r.injections = arm_f.injections() + cam_f.injections() + overrun.injections() + disturbance.injections();
    r.peaks = ctrl->reflex_peaks();
    r.quick_stops = arm_f.quick_stops();
    if (rr.status == sim::RunStatus::task_safe_stopped) {
      // The run stopped at the fault; let the plant go on under the quick stop and time the standstill.
      hal::Nanoseconds t = runner->clock().now();
      for (int k = 0; k < 1000; ++k) {
        t += runner->config().control_period;
        // A push ends when its window does, whether or not the task still runs.
        if (w.kind == FaultKind::link_force && !w.active(t))
          (void)runner->plant().set_external_force(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
        if (runner->advance_world_to(t) != hal::Status::ok) break;
        runner->sim_arm().sample(t);
        r.max_speed_after = std::max(r.max_speed_after, runner->plant().state().qd.cwiseAbs().maxCoeff());
        if (runner->sim_arm().state() == hal::ArmState::quick_stopped) {
          r.standstill_s = hal::to_seconds(t);
          break;
        }
      }
    }
    return r;
  }
};

// Where the faults go: the plan of the default throw starts executing at about 0.26 s and the catch is
// near 1.0 s; 0.5 s is mid-execution, before the catch window, where the ball still matters.
constexpr hal::Nanoseconds kFaultAt = 500'000'000;

FaultWindow window(FaultKind k, double duration_s, int joint = 2, double magnitude = 0.0,
                   hal::Nanoseconds start = kFaultAt) {
  FaultWindow w;
  w.kind = k;
  w.start = start;
  w.duration = hal::from_seconds(duration_s);
  w.joint = joint;
  w.magnitude = magnitude;
  return w;
}

void report(const char* name, const Outcome& r) {
  std::printf("[fault] %-20s final=%-10s fault=%-22s safe_stop_at=%.3f s standstill_at=%.3f s caught=%d "
              "injections=%llu\n",
              name, control::to_string(r.final_state), control::to_string(r.fault), r.safe_stop_s, r.standstill_s,
              r.caught ? 1 : 0, static_cast<unsigned long long>(r.injections));
}

// A stop: the documented fault, logged, detected within `detect_ms` of the injection, quick stop asked
// for, the arm standing still within `stop_ms`, and never a non-finite command.
void expect_stop(const Outcome& r, FaultReason why, hal::Nanoseconds at, double detect_ms, double stop_ms) {
  const double t0 = hal::to_seconds(at);
  EXPECT_GT(r.injections, 0u) << "the fault was never injected";
  EXPECT_GT(r.plan_start_s, 0.0);
  EXPECT_LT(r.plan_start_s, t0) << "the fault must hit an executing plan";
  EXPECT_EQ(r.final_state, ControllerState::safe_stop);
  EXPECT_EQ(r.fault, why);
  EXPECT_TRUE(r.fault_logged);
  EXPECT_DOUBLE_EQ(r.fault_logged_s, r.safe_stop_s);
  ASSERT_GE(r.safe_stop_s, t0);
  EXPECT_LE((r.safe_stop_s - t0) * 1e3, detect_ms);
  EXPECT_GE(r.quick_stops, 1u);
  ASSERT_GE(r.standstill_s, 0.0) << "the arm did not stand still within 1 s of the stop";
  EXPECT_LE((r.standstill_s - t0) * 1e3, stop_ms);
  EXPECT_EQ(r.non_finite_commands, 0);
}

class FaultCampaign : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { campaign_ = new Campaign(); }
  static void TearDownTestSuite() {
    delete campaign_;
    campaign_ = nullptr;
  }
  static Campaign* campaign_;
};
Campaign* FaultCampaign::campaign_ = nullptr;

TEST_F(FaultCampaign, NoFaultCatches) {
  const Outcome r = campaign_->run(FaultWindow{});
  report("none", r);
  std::printf("[reflex] peaks: limit overshoot %.4f rad, velocity %.3f of qd_max, torque %.3f of tau_max, tracking "
              "%.4f rad, TCP %.3f m/s, elbow %.3f m/s, external torque %.3f N m (%.3f of the threshold)\n",
              r.peaks.limit_overshoot_rad, r.peaks.velocity_fraction, r.peaks.torque_fraction,
              r.peaks.tracking_error_rad, r.peaks.tcp_speed_mps, r.peaks.elbow_speed_mps, r.peaks.external_torque_nm,
              r.peaks.external_torque_fraction);
  EXPECT_TRUE(r.caught);
  EXPECT_EQ(r.fault, FaultReason::none);
  EXPECT_FALSE(r.fault_logged);
  EXPECT_EQ(r.non_finite_commands, 0);
}

// Determinism: the reference run (the default throw, seed 1, no fault) twice in one process gives the same
// command stream bit for bit, and its hash is pinned: ONE value for the Release build (GCC -O2) and the
// sanitizer build (clang or GCC, -O1 + ASan/UBSan). The pin catches any numeric change anywhere in the
// pipeline (model, DDP, belief, adjustment, controller, plant): when a change is meant, re-pin with the
// value this test prints, and check the other build flavour gives it too. One pin serves both because the
// plant's ABA (sim_hal/src/arm_dynamics.cpp), where one SLP vectorization changes the Release bits, is
// compiled without SLP (sim_hal/CMakeLists.txt, docs/conventions.md). Other build types (Debug, RelWithDebInfo) are not pinned.
TEST_F(FaultCampaign, ReferenceRunIsBitIdenticalAndItsCommandHashIsPinned) {
  const Outcome a = campaign_->run(FaultWindow{});
  const Outcome b = campaign_->run(FaultWindow{});
  EXPECT_EQ(a.command_hash, b.command_hash);
  std::printf("[determinism] reference run command hash 0x%016llx\n", static_cast<unsigned long long>(a.command_hash));
#if defined(RETRO_PINNED_BUILD_RELEASE) || defined(RETRO_PINNED_BUILD_SANITIZE)
  EXPECT_EQ(a.command_hash, 0xaebdf1294bb834e6ull) << "the pin of both the Release and the sanitizer build";
#else
  GTEST_SKIP() << "no pinned hash for this build type";
#endif
}

TEST_F(FaultCampaign, JointNanStopsOnTheSameTick) {
  const Outcome r = campaign_->run(window(FaultKind::joint_nan, 0.01));
  report("joint_nan", r);
  expect_stop(r, FaultReason::non_finite_joint_state, kFaultAt, 1.0, 400.0);
}

TEST_F(FaultCampaign, JointInfStopsOnTheSameTick) {
  const Outcome r = campaign_->run(window(FaultKind::joint_inf, 0.01));
  report("joint_inf", r);
  expect_stop(r, FaultReason::non_finite_joint_state, kFaultAt, 1.0, 400.0);
}

TEST_F(FaultCampaign, FrozenJointSensorStopsAfterTheStaleLimit) {
  // joint_stale_s = 5 ms: the stamp stops advancing, the sixth unchanged stamp trips.
  const Outcome r = campaign_->run(window(FaultKind::joint_frozen, 0.1));
  report("joint_frozen", r);
  expect_stop(r, FaultReason::stale_joint_state, kFaultAt, 7.0, 400.0);
}

TEST_F(FaultCampaign, EncoderJumpStopsOnTheSameTick) {
  const Outcome r = campaign_->run(window(FaultKind::encoder_jump, 0.0, 3, 0.05));
  report("encoder_jump", r);
  expect_stop(r, FaultReason::joint_state_jump, kFaultAt, 1.0, 400.0);
}

TEST_F(FaultCampaign, DriveFaultStopsOnTheSameTick) {
  const Outcome r = campaign_->run(window(FaultKind::drive_fault, 0.01, 5));
  report("drive_fault", r);
  // ControllerTask sees ArmState::fault, lets the controller log arm_fault, then quick-stops.
  expect_stop(r, FaultReason::arm_fault, kFaultAt, 1.0, 400.0);
}

TEST_F(FaultCampaign, CameraDropoutOf100msIsRiddenThroughAndStillCatches) {
  // ball_stale_s = 200 ms: a 100 ms dropout keeps executing on the prediction; the catch still happens.
  const Outcome r = campaign_->run(window(FaultKind::camera_dropout, 0.1));
  report("camera_dropout", r);
  EXPECT_GT(r.injections, 0u);
  EXPECT_EQ(r.fault, FaultReason::none);
  EXPECT_TRUE(r.caught);
  EXPECT_EQ(r.non_finite_commands, 0);
}

// The ball stops mattering ball_stale_s before the catch window (t_i - 0.15 s - 0.2 s, about 0.66 s on this
// throw: the hand may occlude the ball near the catch and the plan is committed by then). So a long
// dropout must start early to be a fault: 400 ms from 0.3 s stops 200 ms after the last frame.
constexpr hal::Nanoseconds kEarly = 300'000'000;

TEST_F(FaultCampaign, CameraDropoutLongerThanTheStaleLimitStops) {
  const Outcome r = campaign_->run(window(FaultKind::camera_dropout, 0.4, 0, 0.0, kEarly));
  report("camera_dropout_400", r);
  expect_stop(r, FaultReason::stale_ball_sensor, kEarly, 205.0, 600.0);
}

TEST_F(FaultCampaign, LateLongDropoutIsRiddenThroughByDesign) {
  // The same 400 ms dropout from 0.5 s: the last frame ages out after the ball stopped mattering.
  const Outcome r = campaign_->run(window(FaultKind::camera_dropout, 0.4));
  report("camera_dropout_late", r);
  EXPECT_GT(r.injections, 0u);
  EXPECT_EQ(r.fault, FaultReason::none);
  EXPECT_EQ(r.non_finite_commands, 0);
}

TEST_F(FaultCampaign, NanBallObservationsAreRejectedAndTheCatchContinues) {
  // The tracker rejects non-finite frames (belief::TrackerStatus), so 100 ms of NaN frames is a dropout.
  const Outcome r = campaign_->run(window(FaultKind::ball_nan, 0.1));
  report("ball_nan", r);
  EXPECT_GT(r.injections, 0u);
  EXPECT_EQ(r.fault, FaultReason::none);
  EXPECT_TRUE(r.caught);
  EXPECT_EQ(r.non_finite_commands, 0);
}

TEST_F(FaultCampaign, FrozenCameraStopsAfterTheStaleLimit) {
  // The same old frame again and again is not news: the tracker rejects it (not newer), so the last
  // fresh frame ages out after ball_stale_s.
  const Outcome r = campaign_->run(window(FaultKind::camera_frozen, 0.4, 0, 0.0, kEarly));
  report("camera_frozen", r);
  expect_stop(r, FaultReason::stale_ball_sensor, kEarly, 205.0, 600.0);
}

TEST_F(FaultCampaign, ShortDeadlineOverrunIsRiddenThrough) {
  // 5 missed ticks (the real-time loop's skip policy): the drives hold the last command, the next tick
  // samples the plan at its own time; the catch still happens.
  const Outcome r = campaign_->run(window(FaultKind::deadline_overrun, 0.005));
  report("deadline_overrun", r);
  EXPECT_EQ(r.injections, 5u);
  EXPECT_EQ(r.fault, FaultReason::none);
  EXPECT_TRUE(r.caught);
  EXPECT_EQ(r.non_finite_commands, 0);
}

TEST_F(FaultCampaign, SolverFailureStopsBeforeAnythingMoves) {
  // A corrupted planner parameter (a NaN cost weight, as a bad configuration write would leave it) makes
  // the first solve's rollout cost non-finite: ddp::begin reports rollout_diverged, the planner failed.
  // The arm is still holding home when this happens; it stays there (quick stop from standstill).
  control::PlannerSettings<double> ps;
  ps.weights.position = std::numeric_limits<double>::quiet_NaN();
  const Outcome r = campaign_->run(FaultWindow{}, ps);
  report("solver_failure", r);
  EXPECT_EQ(r.final_state, ControllerState::safe_stop);
  EXPECT_EQ(r.fault, FaultReason::solver_failure);
  EXPECT_TRUE(r.fault_logged);
  EXPECT_LT(r.plan_start_s, 0.0) << "no plan may start executing";
  EXPECT_FALSE(r.caught);
  EXPECT_GE(r.quick_stops, 1u);
  ASSERT_GE(r.standstill_s, 0.0);
  EXPECT_LE(r.standstill_s - r.safe_stop_s, 0.2);
  EXPECT_EQ(r.non_finite_commands, 0);
}


// ---- Reflexes on the measured state (control/reflexes.hpp) --------------------------------------------
// Each real cause is injected on the plant or at the drive, with the other reflexes left on unless the
// case says otherwise: a case turns a reflex off only where that reflex would catch the same cause first
// (a runaway joint is too fast before it reaches its position limit), so that each reflex is shown to
// trip on its own. Times are simulated ticks from the injection; the bounds are asserted.

namespace reflex_cases {

FaultWindow push(int frame, const Eigen::Vector3d& force_n, double duration_s) {
  FaultWindow w = window(FaultKind::link_force, duration_s, frame);
  w.force_n = force_n;
  return w;
}

// The default settings with the named reflexes off (bits of Off): each case turns off only the ones that
// catch the same cause first.
enum Off : unsigned { kTracking = 1, kVelocity = 2, kTcp = 4, kElbow = 8, kEncoder = 16 };
control::ControllerSettings<double> without(unsigned off) {
  control::ControllerSettings<double> cs;
  if (off & kTracking) cs.reflexes.tracking_error_rad = 0.0;
  if (off & kVelocity) cs.reflexes.velocity_limit_fraction = 0.0;
  if (off & kTcp) cs.reflexes.tcp_speed_mps = 0.0;
  if (off & kElbow) cs.reflexes.elbow_speed_mps = 0.0;
  if (off & kEncoder) cs.max_joint_speed_rad_s = 100.0;  // the encoder plausibility check sees the speed too
  return cs;
}

void report_reflex(const char* name, const Outcome& r) {
  report(name, r);
  std::printf("[reflex] %-20s trip %.0f ms after the injection, standstill %.0f ms after; peaks: velocity %.2f, "
              "tracking %.4f rad, TCP %.2f m/s, elbow %.2f m/s, external %.1f N m\n",
              name, (r.safe_stop_s - hal::to_seconds(kFaultAt)) * 1e3, (r.standstill_s - hal::to_seconds(kFaultAt)) * 1e3,
              r.peaks.velocity_fraction, r.peaks.tracking_error_rad, r.peaks.tcp_speed_mps, r.peaks.elbow_speed_mps,
              r.peaks.external_torque_nm);
}

}  // namespace reflex_cases

using reflex_cases::kElbow;
using reflex_cases::kEncoder;
using reflex_cases::kTcp;
using reflex_cases::kTracking;
using reflex_cases::kVelocity;

TEST_F(FaultCampaign, PushOnTheElbowIsACollision) {
  // 100 N sideways on the elbow (the origin of frame 4) for 50 ms: someone walks into the arm. The push
  // also speeds the arm past a joint's velocity limit and away from its command; those reflexes are off here.
  const control::ControllerSettings<double> cs = reflex_cases::without(kVelocity | kTracking);
  const Outcome r = campaign_->run(reflex_cases::push(4, Eigen::Vector3d(0.0, 100.0, 0.0), 0.05), {}, cs);
  reflex_cases::report_reflex("push_elbow", r);
  expect_stop(r, FaultReason::collision, kFaultAt, 20.0, 400.0);
}

TEST_F(FaultCampaign, PushOnTheHandIsACollision) {
  // 30 N downwards on the TCP for 50 ms.
  const Outcome r = campaign_->run(reflex_cases::push(9, Eigen::Vector3d(0.0, 0.0, -30.0), 0.05));
  reflex_cases::report_reflex("push_hand", r);
  expect_stop(r, FaultReason::collision, kFaultAt, 20.0, 400.0);
}

TEST_F(FaultCampaign, WrongPayloadIsAnExternalTorque) {
  // The hand suddenly carries 3 kg (the Panda's rated payload) where the model has 0.1 kg.
  FaultWindow w = window(FaultKind::payload, 0.0);
  w.magnitude = 3.0;
  const Outcome r = campaign_->run(w);
  reflex_cases::report_reflex("payload_3kg", r);
  expect_stop(r, FaultReason::collision, kFaultAt, 50.0, 400.0);
}

TEST_F(FaultCampaign, StuckDriveIsATrackingError) {
  // Joint 1's drive (the base rotation) keeps its last torque while the plan moves on.
  const Outcome r = campaign_->run(window(FaultKind::drive_stuck, 0.0, 0));
  reflex_cases::report_reflex("drive_stuck", r);
  expect_stop(r, FaultReason::tracking_error, kFaultAt, 300.0, 700.0);
}

TEST_F(FaultCampaign, LaggingDriveIsATrackingError) {
  // Joint 1's drive follows its torque through a 200 ms lag.
  const Outcome r = campaign_->run(window(FaultKind::drive_lag, 0.0, 0, 0.2));
  reflex_cases::report_reflex("drive_lag", r);
  expect_stop(r, FaultReason::tracking_error, kFaultAt, 300.0, 700.0);
}

TEST_F(FaultCampaign, RunawayDriveIsAJointVelocityLimit) {
  // Joint 7's drive adds 8 N m to every command: it runs away. The tracking-error reflex would see the
  // same runaway; off here so that the velocity reflex is shown on its own.
  const control::ControllerSettings<double> cs = reflex_cases::without(kTracking);
  const Outcome r = campaign_->run(window(FaultKind::drive_offset, 0.0, 6, 8.0), {}, cs);
  reflex_cases::report_reflex("runaway_velocity", r);
  expect_stop(r, FaultReason::joint_velocity_limit, kFaultAt, 100.0, 500.0);
}

TEST_F(FaultCampaign, RunawayDriveIsAPositionLimitWhenNothingElseCatchesIt) {
  // The same runaway with the velocity, tracking and Cartesian reflexes off: it ends at joint 7's limit.
  const control::ControllerSettings<double> cs = reflex_cases::without(kTracking | kVelocity | kTcp | kElbow | kEncoder);
  const Outcome r = campaign_->run(window(FaultKind::drive_offset, 0.0, 6, 8.0), {}, cs);
  reflex_cases::report_reflex("runaway_position", r);
  expect_stop(r, FaultReason::joint_position_limit, kFaultAt, 300.0, 800.0);
}

TEST_F(FaultCampaign, RunawayShoulderIsATcpSpeedLimit) {
  // Joint 2's drive adds 200 N m (it runs at its torque limit); with the joint-velocity, tracking and
  // elbow reflexes off, the hand's speed trips.
  const control::ControllerSettings<double> cs = reflex_cases::without(kTracking | kVelocity | kElbow | kEncoder);
  const Outcome r = campaign_->run(window(FaultKind::drive_offset, 0.0, 1, 200.0), {}, cs);
  reflex_cases::report_reflex("runaway_tcp", r);
  expect_stop(r, FaultReason::tcp_speed_limit, kFaultAt, 300.0, 1000.0);
}

TEST_F(FaultCampaign, RunawayShoulderIsAnElbowSpeedLimit) {
  // The same runaway with the TCP reflex off instead of the elbow's: the elbow's speed trips.
  const control::ControllerSettings<double> cs = reflex_cases::without(kTracking | kVelocity | kTcp | kEncoder);
  const Outcome r = campaign_->run(window(FaultKind::drive_offset, 0.0, 1, 200.0), {}, cs);
  reflex_cases::report_reflex("runaway_elbow", r);
  expect_stop(r, FaultReason::elbow_speed_limit, kFaultAt, 300.0, 800.0);
}

TEST(FaultCampaignTorque, RunawayDriveBeyondTheJointRatingIsATorqueLimit) {
  // A drive whose own limit is above the joint's rating (the plant does not saturate) adds 20 N m to
  // joint 7's command: the measured torque passes 1.05 x 12 N m.
  sim::SimConfig sc;
  sc.plant.actuator.saturate_torque = false;
  Campaign campaign(sc);
  const Outcome r = campaign.run(window(FaultKind::drive_offset, 0.0, 6, 20.0));
  reflex_cases::report_reflex("runaway_torque", r);
  expect_stop(r, FaultReason::joint_torque_limit, kFaultAt, 5.0, 400.0);
}

}  // namespace
