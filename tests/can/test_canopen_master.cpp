// The CANopen master against seven simulated CiA 402 drives on the in-memory bus (no kernel needed).
#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>

#include "can_test_rig.hpp"
#include "retro/sim/drives/memory_can_bus.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"

using namespace retro;
namespace ds = hal::cia402;

namespace {
constexpr hal::Nanoseconds kPeriod = 1'000'000;

struct Rig {
  sim::MemoryCanBus bus;
  hal::CanopenMaster master;
  sim::SimDriveSet drives;
  hal::Nanoseconds t = kPeriod;
  explicit Rig(bool fd = false, sim::JointPlant* plant = nullptr)
      : master(bus.endpoint(0), test::test_master_config(fd)),
        drives(bus.endpoint(1), test::test_drive_configs(), plant) {}
  void step() {
    master.cycle_input(t);
    master.cycle_output(t);
    drives.poll(t);
    t += kPeriod;
  }
  void step_with(const hal::ArmCommand& c) {
    master.cycle_input(t);
    (void)master.write(c);
    master.cycle_output(t);
    drives.poll(t);
    t += kPeriod;
  }
  // Runs until pred() or the budget; returns the cycles used (budget + 1 on failure).
  template <typename P>
  int run_until(P pred, int budget) {
    for (int i = 0; i < budget; ++i) {
      if (pred()) return i;
      step();
    }
    return pred() ? budget : budget + 1;
  }
  bool boot_and_enable(hal::ControlMode mode) {
    if (master.start(t) != hal::Status::ok) return false;
    drives.boot(t);
    if (run_until([&] { return master.phase() == hal::MasterPhase::operational; }, 500) > 500) return false;
    if (master.enable(mode) != hal::Status::ok) return false;
    return run_until([&] { return master.state() == hal::ArmState::enabled; }, 500) <= 500;
  }
};
}  // namespace

TEST(CanopenMaster, BootsSevenDrivesToOperationEnabled) {
  Rig r;
  ASSERT_EQ(r.master.start(r.t), hal::Status::ok);
  r.drives.boot(r.t);
  const int boot = r.run_until([&] { return r.master.phase() == hal::MasterPhase::operational; }, 500);
  ASSERT_LE(boot, 500) << to_string(r.master.phase()) << " " << to_string(r.master.trip_reason());
  for (int i = 0; i < 7; ++i) {
    // Segmented upload of 0x1008 and the PDO mapping the drive actually accepted over SDO.
    EXPECT_STREQ(r.master.axis(i).device_name.data(), ("retro sim drive " + std::to_string(i + 1)).c_str());
    std::uint8_t buf[4];
    std::size_t n = 0;
    ASSERT_EQ(r.drives.drive(i).read(0x1600, 3, buf, 4, n), 0u);
    EXPECT_EQ(hal::canopen::get_u32(buf), 0x607A0020u);
    ASSERT_EQ(r.drives.drive(i).read(0x1A01, 2, buf, 4, n), 0u);
    EXPECT_EQ(hal::canopen::get_u32(buf), 0x60770010u);
    ASSERT_EQ(r.drives.drive(i).read(0x1017, 0, buf, 4, n), 0u);
    EXPECT_EQ(hal::canopen::get_u16(buf), 10u);
    EXPECT_EQ(r.drives.drive(i).nmt(), hal::canopen::NmtState::operational);
  }
  EXPECT_EQ(r.master.state(), hal::ArmState::disabled);
  hal::ArmCommand c{};
  EXPECT_EQ(r.master.write(c), hal::Status::invalid_argument);  // torque command, position mode
  c.mode = hal::ControlMode::position;
  EXPECT_EQ(r.master.write(c), hal::Status::not_ready);
  ASSERT_EQ(r.master.enable(hal::ControlMode::position), hal::Status::ok);
  const int en = r.run_until([&] { return r.master.state() == hal::ArmState::enabled; }, 50);
  EXPECT_LE(en, 10);  // shutdown, switch on, enable operation: a few SYNCs
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(r.drives.drive(i).power(), ds::PowerState::operation_enabled);
    EXPECT_EQ(r.drives.drive(i).mode(), 8);
  }
  EXPECT_EQ(r.master.counters().trips, 0u);
  EXPECT_EQ(r.master.counters().malformed_frames, 0u);
}

TEST(CanopenMaster, PositionModeTracksWithinQuantisationAndLimits) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  hal::ArmCommand c{};
  c.mode = hal::ControlMode::position;
  hal::JointState js{};
  double max_err = 0;
  for (int k = 0; k < 1000; ++k) {
    const double s = 1e-3 * k;
    for (int i = 0; i < 7; ++i) c.value[i] = 0.1 * (i + 1) * (1.0 - std::cos(2.0 * s)) / 7.0;  // starts at rest
    r.step_with(c);
    // After the SYNC the drive stands where the master commanded, to one increment.
    for (int i = 0; i < 7; ++i) {
      const double q = r.drives.drive(i).measurement().q;
      max_err = std::max(max_err, std::fabs(q - c.value[i]) / test::test_axis(i).units.rad_per_increment());
    }
  }
  EXPECT_LE(max_err, 0.5 + 1e-6);
  r.master.cycle_input(r.t);  // the TPDOs answering the last SYNC
  ASSERT_EQ(r.master.read(js), hal::Status::ok);
  EXPECT_NEAR(js.q[2], c.value[2], 1e-5);
  // A 1 rad step is shaped: per cycle at most qd_max * dt.
  const std::int32_t before = r.drives.drive(0).target_position();
  c.value[0] += 1.0;
  r.step_with(c);
  const double moved = (r.drives.drive(0).target_position() - before) * test::test_axis(0).units.rad_per_increment();
  EXPECT_LE(std::fabs(moved), 2.5e-3 + 1e-6);
  EXPECT_GT(r.master.counters().limited_commands, 0u);
  c.value[3] = NAN;
  EXPECT_EQ(r.master.write(c), hal::Status::invalid_argument);
  c.mode = hal::ControlMode::torque;
  c.value.setZero();
  EXPECT_EQ(r.master.write(c), hal::Status::invalid_argument);
}

TEST(CanopenMaster, CanFdLayoutCarriesEverythingInOneTpdo) {
  Rig r(true);
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position)) << to_string(r.master.trip_reason());
  std::uint8_t buf[4];
  std::size_t n = 0;
  ASSERT_EQ(r.drives.drive(3).read(0x1A00, 0, buf, 4, n), 0u);
  EXPECT_EQ(buf[0], 5);  // statusword, mode display, position, velocity, torque
  ASSERT_EQ(r.drives.drive(3).read(0x1801, 1, buf, 4, n), 0u);
  EXPECT_TRUE(hal::canopen::get_u32(buf) & 0x80000000u);  // TPDO2 disabled
  const std::uint64_t before = r.bus.frames();
  for (int k = 0; k < 100; ++k) r.step();
  EXPECT_NEAR((r.bus.frames() - before) / 100.0, 15.7, 0.2);  // SYNC + 7 RPDO + 7 TPDO + heartbeats
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
}

// A mode change while the axes are powered is refused (it would re-map in pre-operational, where the
// drives' SYNC watchdog quick-stops them and the arm would stay `enabling`; found by the master fuzzer's
// seeds, docs/fuzzing.md); the arm keeps running in the old mode, and after disable() the change works.
TEST(CanopenMaster, ModeChangeWhileEnabledIsRefused) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  EXPECT_EQ(r.master.enable(hal::ControlMode::torque), hal::Status::not_ready);
  hal::ArmCommand c{};
  c.mode = hal::ControlMode::position;
  hal::JointState js{};
  ASSERT_EQ(r.master.read(js), hal::Status::ok);
  for (int i = 0; i < 7; ++i) c.value[i] = js.q[i];
  for (int k = 0; k < 100; ++k) r.step_with(c);
  EXPECT_EQ(r.master.state(), hal::ArmState::enabled);
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
  EXPECT_EQ(r.master.enable(hal::ControlMode::position), hal::Status::ok);  // same mode: accepted
  ASSERT_EQ(r.master.disable(), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::disabled; }, 20), 20);
  ASSERT_EQ(r.master.enable(hal::ControlMode::torque), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::enabled; }, 500), 500)
      << to_string(r.master.trip_reason());
}

TEST(CanopenMaster, TorqueModeRemapsAndQuantises) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  ASSERT_EQ(r.master.disable(), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::disabled; }, 20), 20);
  ASSERT_EQ(r.master.enable(hal::ControlMode::torque), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::enabled; }, 500), 500)
      << to_string(r.master.trip_reason());
  std::uint8_t buf[4];
  std::size_t n = 0;
  ASSERT_EQ(r.drives.drive(0).read(0x1600, 3, buf, 4, n), 0u);
  EXPECT_EQ(hal::canopen::get_u32(buf), 0x60710010u);
  hal::ArmCommand c{};
  c.mode = hal::ControlMode::torque;
  for (int k = 0; k < 200; ++k) {
    for (int i = 0; i < 7; ++i) c.value[i] = 0.05 * (i + 1);
    r.step_with(c);
  }
  for (int i = 0; i < 7; ++i) {
    const double q = test::test_axis(i).units.joint_Nm_per_mille();
    EXPECT_NEAR(r.drives.drive(i).target_torque() * q, c.value[i], 0.5 * q + 1e-9) << i;
    EXPECT_EQ(r.drives.drive(i).mode(), 10);
  }
}

namespace {
void expect_safe_state(Rig& r, hal::TripReason why, int extra_budget = 0) {
  const int quick = test::test_master_config().quick_stop_cycles;
  const int n = r.run_until([&] { return r.master.trip_reason() != hal::TripReason::none; }, 100 + extra_budget);
  ASSERT_LE(n, 100 + extra_budget) << "no trip";
  EXPECT_EQ(r.master.trip_reason(), why) << to_string(r.master.trip_reason());
  EXPECT_EQ(r.master.state(), hal::ArmState::quick_stopping);
  // Quick stop reaches every responsive drive, then disable voltage within quick_stop_cycles + 2.
  // Bound: quick_stop_cycles of quick stop, disable voltage, one SYNC to act, one cycle to confirm.
  const int m = r.run_until([&] { return r.master.safe_state_reached(); }, quick + 3);
  EXPECT_LE(m, quick + 3);
  // The figures of docs/faults.md: cycles (1 ms) from the injection to the trip and on to the safe state.
  std::printf("[fault] %-16s trip after %d cycles, safe state %d cycles later\n", to_string(r.master.trip_reason()),
              n, m);
  EXPECT_EQ(r.master.state(), hal::ArmState::fault);
  for (int i = 0; i < 7; ++i) {
    const auto p = r.drives.drive(i).power();
    EXPECT_TRUE(p != ds::PowerState::operation_enabled && p != ds::PowerState::quick_stop_active) << i << " " << ds::to_string(p);
  }
  hal::ArmCommand c{};
  c.mode = hal::ControlMode::position;
  EXPECT_EQ(r.master.write(c), hal::Status::not_ready);
  EXPECT_EQ(r.master.enable(hal::ControlMode::position), hal::Status::not_ready);
}
}  // namespace

TEST(CanopenMasterSafety, DriveFaultViaEmcyAndStatuswordThenReset) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  r.drives.inject_fault(2, 0x2310);
  expect_safe_state(r, hal::TripReason::emcy);
  EXPECT_EQ(r.drives.drive(2).power(), ds::PowerState::fault);
  hal::JointState js{};
  EXPECT_EQ(r.master.read(js), hal::Status::fault);
  EXPECT_TRUE(js.flags[2] & hal::joint_flag::fault);
  // Fault reset after the cause is gone, then enable again.
  r.drives.drive(2).clear_fault();
  ASSERT_EQ(r.master.disable(), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::disabled; }, 20), 20);
  EXPECT_EQ(r.drives.drive(2).power(), ds::PowerState::switch_on_disabled);
  ASSERT_EQ(r.master.enable(hal::ControlMode::position), hal::Status::ok);
  EXPECT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::enabled; }, 20), 20);
}

TEST(CanopenMasterSafety, HeartbeatLoss) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  r.drives.drive(4).set_heartbeat_enabled(false);
  expect_safe_state(r, hal::TripReason::heartbeat_lost);
  EXPECT_EQ(r.master.trip_axis(), 4);
}

TEST(CanopenMasterSafety, WrongLengthPdo) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  r.drives.drive(6).set_tpdo_length_error(true);
  expect_safe_state(r, hal::TripReason::wrong_length);
  EXPECT_GT(r.master.counters().malformed_frames, 0u);
}

TEST(CanopenMasterSafety, UnknownCobIdFlood) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  // A few unknown frames are counted and ignored.
  hal::CanFrame junk{};
  junk.id = 0x7E5;
  junk.len = 8;
  for (int k = 0; k < 10; ++k) r.bus.inject(junk);
  r.step();
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
  EXPECT_EQ(r.master.counters().unknown_frames, 10u);
  for (int k = 0; k < 200; ++k) r.bus.inject(junk);
  expect_safe_state(r, hal::TripReason::unknown_flood);
}

// A frame only a master sends (here an RPDO1 to node 3, as a second master would command that drive)
// trips the safe state; so do a SYNC and an NMT command.
TEST(CanopenMasterSafety, SecondMasterOnTheBusTrips) {
  for (const std::uint32_t id : {0x203u, 0x080u, 0x000u}) {
    Rig r;
    ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
    for (int k = 0; k < 20; ++k) r.step();
    ASSERT_EQ(r.master.trip_reason(), hal::TripReason::none);
    hal::CanFrame f{};
    f.id = id;
    f.len = id == 0x203u ? 7 : (id == 0 ? 2 : 0);
    r.bus.inject(f);
    expect_safe_state(r, hal::TripReason::foreign_master);
    EXPECT_GE(r.master.counters().unexpected_frames, 1u);
  }
}

TEST(CanopenMasterSafety, BusOffErrorFrame) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  hal::CanFrame e{};
  e.flags = hal::can_flag::error;
  e.id = hal::can_error_class::bus_off;
  e.len = 8;
  r.bus.inject(e);
  expect_safe_state(r, hal::TripReason::bus_off);
  EXPECT_TRUE(r.master.last_bus_error().bus_off);
}

TEST(CanopenMasterSafety, SilentDriveGoesStale) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  r.drives.drive(1).set_silent(true);
  const int quick = test::test_master_config().quick_stop_cycles;
  const int n = r.run_until([&] { return r.master.trip_reason() != hal::TripReason::none; }, 10);
  ASSERT_LE(n, 10);
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::stale);
  std::printf("[fault] stale            trip after %d cycles\n", n);
  EXPECT_EQ(r.master.trip_axis(), 1);
  // The silent drive cannot be reached; the others reach the safe state.
  EXPECT_LE(r.run_until([&] {
    for (int i = 0; i < 7; ++i)
      if (i != 1 && r.drives.drive(i).power() != ds::PowerState::switch_on_disabled) return false;
    return true;
  }, quick + 5), quick + 5);
}

TEST(CanopenMasterSafety, MissedSyncWindows) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  for (int k = 0; k < 5 && r.master.trip_reason() == hal::TripReason::none; ++k) {
    r.t += 2 * kPeriod;  // the executor is late
    r.step();
  }
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::missed_sync);
  EXPECT_GE(r.master.counters().missed_syncs, 3u);
  std::printf("[fault] missed_sync      trip after %llu late cycles\n",
              static_cast<unsigned long long>(r.master.counters().missed_syncs));
}

TEST(CanopenMasterSafety, UserQuickStopHoldsUntilDisable) {
  Rig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  ASSERT_EQ(r.master.quick_stop(), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::quick_stopped; }, 50), 50);
  r.step();
  EXPECT_EQ(r.master.state(), hal::ArmState::quick_stopped);
  EXPECT_EQ(r.master.enable(hal::ControlMode::position), hal::Status::not_ready);
  ASSERT_EQ(r.master.disable(), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::disabled; }, 10), 10);
  ASSERT_EQ(r.master.enable(hal::ControlMode::position), hal::Status::ok);
  EXPECT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::enabled; }, 20), 20);
}

TEST(CanopenMaster, CyclesAllocateNothingAndRepeatBitIdentically) {
  auto run = [](bool check_alloc, std::uint64_t& hash) {
    Rig r;
    EXPECT_TRUE(r.boot_and_enable(hal::ControlMode::position));
    hal::ArmCommand c{};
    c.mode = hal::ControlMode::position;
    hal::JointState js{};
    test::BitHash h;
    auto body = [&] {
      for (int k = 0; k < 500; ++k) {
        for (int i = 0; i < 7; ++i) c.value[i] = 0.2 * std::sin(3e-3 * k + i) - 0.2 * std::sin(static_cast<double>(i));
        r.master.cycle_input(r.t);
        (void)r.master.read(js);
        (void)r.master.write(c);
        r.master.cycle_output(r.t);
        r.drives.poll(r.t);
        r.t += kPeriod;
        h.add(js.q);
      }
    };
    if (check_alloc) {
      RETRO_EXPECT_NO_ALLOCATION(body());
    } else {
      body();
    }
    hash = h.value();
  };
  std::uint64_t a = 0, b = 1;
  run(true, a);
  run(false, b);
  EXPECT_EQ(a, b);
}

#ifdef RETRO_SIM_DRIVES_HAVE_PLANT
#include "retro/sim/drives/plant_joints.hpp"

// Hardware-in-the-loop style: the drives are backed by the CVODE arm plant. The same position
// trajectory sent over CAN and straight into a second plant gives the same motion, up to the encoder
// and target quantisation.
TEST(CanopenMasterHil, PositionTrajectoryOverCanMatchesTheDirectPlant) {
  const hal::JointVector q0 = (hal::JointVector() << 0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8).finished();
  sim::Plant plant;
  ASSERT_EQ(plant.reset(q0, hal::JointVector::Zero(), plant.gravity_torque(q0)), sim::PlantStatus::ok);
  sim::PlantJoints joints(plant);
  Rig r(false, &joints);
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  hal::ArmCommand c{};
  c.mode = hal::ControlMode::position;
  hal::JointState js{};
  r.master.cycle_input(r.t);
  ASSERT_EQ(r.master.read(js), hal::Status::ok);
  // The direct plant starts where the CAN plant stands now, in position mode.
  const sim::PlantState s0 = plant.state();
  sim::Plant direct;
  ASSERT_EQ(direct.reset(s0.q, s0.qd, s0.tau_act, s0.time_s), sim::PlantStatus::ok);
  ASSERT_EQ(direct.set_drive_mode(sim::DriveMode::position), sim::PlantStatus::ok);
  double max_diff = 0;
  const hal::JointVector start = js.q;
  for (int k = 1; k <= 500; ++k) {
    for (int i = 0; i < 7; ++i) c.value[i] = start[i] + 0.05 * (1.0 - std::cos(4e-3 * k));
    (void)r.master.write(c);
    r.master.cycle_output(r.t);
    r.drives.poll(r.t);
    r.t += kPeriod;
    r.master.cycle_input(r.t);
    ASSERT_EQ(direct.set_command(c.value), sim::PlantStatus::ok);
    ASSERT_EQ(direct.advance_to(direct.time_s() + 1e-3), sim::PlantStatus::ok);
    max_diff = std::max(max_diff, (plant.state().q - direct.state().q).cwiseAbs().maxCoeff());
  }
  ASSERT_EQ(joints.status(), sim::PlantStatus::ok);
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
  EXPECT_EQ(joints.mode(), sim::DriveMode::position);
  // Differences: the direct plant's reset (its drive loop starts afresh, decaying within ~0.1 s) and
  // the target quantum (1.2e-7 rad at joints 1-4) through the drive loop.
  const double final_diff = (plant.state().q - direct.state().q).cwiseAbs().maxCoeff();
  std::printf("[ info ] CAN vs direct plant, 0.5 s CSP trajectory: max |dq| = %.3g rad, final %.3g rad\n", max_diff,
              final_diff);
  EXPECT_LT(max_diff, 5e-5);
  EXPECT_LT(final_diff, 16 * test::test_axis(0).units.rad_per_increment());
  EXPECT_EQ(r.master.counters().limited_commands, 0u);  // a smooth trajectory passes the limiter unshaped
  EXPECT_GT((plant.state().q - s0.q).cwiseAbs().maxCoeff(), 0.01);  // it really moved
}
#endif
