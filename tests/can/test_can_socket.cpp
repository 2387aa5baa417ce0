// SocketCAN on a real kernel (vcan0): run inside the QEMU VM (tests/vm) or on a host where
// `ip link add dev vcan0 type vcan; ip link set vcan0 mtu 72 up` works. Skipped when vcan0 is absent.
// can-utils is the independent peer: candump records what our master sends, cansend/cangen inject
// malformed and unexpected frames.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "can_test_rig.hpp"
#include "retro/hal/linux/bus_load.hpp"
#include "retro/hal/linux/socketcan.hpp"
#include "retro/sim/drives/socketcan_lockstep_link.hpp"

using namespace retro;
namespace ds = hal::cia402;

extern char** environ;

namespace {
constexpr const char* kIf = "vcan0";
constexpr hal::Nanoseconds kPeriod = 1'000'000;

bool have_vcan() { return if_nametoindex(kIf) != 0; }
#define REQUIRE_VCAN() \
  if (!have_vcan()) GTEST_SKIP() << "no vcan0 (runs in the QEMU VM: ctest -L vm)"

void open_socket(hal::SocketCan& s, bool fd = true) {
  hal::SocketCanConfig c{};
  c.interface = kIf;
  c.fd = fd;
  EXPECT_EQ(s.open(c), hal::CanStatus::ok) << s.last_errno();
}

struct VcanRig {
  hal::SocketCan master_sock, drive_sock;
  hal::CanopenMaster master;
  sim::SimDriveSet drives;
  hal::Nanoseconds t = kPeriod;
  useconds_t pace_us = 0;  // real time between cycles, so that a slow peer (candump under TCG) keeps up
  explicit VcanRig(bool fd = false)
      : master(master_sock, test::test_master_config(fd)), drives(drive_sock, test::test_drive_configs()) {
    hal::SocketCanConfig c{};
    c.interface = kIf;
    c.fd = fd;
    EXPECT_EQ(master_sock.open(c), hal::CanStatus::ok);
    EXPECT_EQ(drive_sock.open(c), hal::CanStatus::ok);
  }
  void step() {
    master.cycle_input(t);
    master.cycle_output(t);
    (void)drive_sock.wait_readable(2'000'000);
    drives.poll(t);
    (void)master_sock.wait_readable(2'000'000);
    t += kPeriod;
    if (pace_us) usleep(pace_us);
  }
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
    if (run_until([&] { return master.phase() == hal::MasterPhase::operational; }, 1000) > 1000) return false;
    if (master.enable(mode) != hal::Status::ok) return false;
    return run_until([&] { return master.state() == hal::ArmState::enabled; }, 200) <= 200;
  }
};

// Runs a can-utils command in the background (stdout to `out`), returns its pid.
pid_t spawn(const std::vector<std::string>& args, const char* out) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}
int run(const std::string& cmd) { return std::system(cmd.c_str()); }
}  // namespace

TEST(SocketCan, ClassicAndFdRoundTripWithFiltersAndTimestamps) {
  REQUIRE_VCAN();
  hal::SocketCan a, b;
  open_socket(a);
  open_socket(b);
  hal::SocketCan filtered;
  const hal::CanFilter only{0x123, 0x7FF};
  hal::SocketCanConfig fc{};
  fc.interface = kIf;
  fc.filters = &only;
  fc.filter_count = 1;
  ASSERT_EQ(filtered.open(fc), hal::CanStatus::ok);
  hal::CanFrame f[2]{};
  f[0].id = 0x123;
  f[0].len = 8;
  for (int i = 0; i < 8; ++i) f[0].data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
  f[1].id = 0x456;
  f[1].flags = hal::can_flag::fd | hal::can_flag::brs;
  f[1].len = 64;
  for (int i = 0; i < 64; ++i) f[1].data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(0xA0 + i);
  std::size_t sent = 0;
  ASSERT_EQ(a.send(f, 2, sent), hal::CanStatus::ok);
  ASSERT_EQ(sent, 2u);
  ASSERT_EQ(b.wait_readable(100'000'000), hal::CanStatus::ok);
  hal::CanFrame r[8]{};
  std::size_t n = 0;
  for (int k = 0; k < 10 && n < 2; ++k) {
    std::size_t m = 0;
    ASSERT_EQ(b.receive(r + n, 8 - n, m), hal::CanStatus::ok);
    n += m;
    if (n < 2) (void)b.wait_readable(10'000'000);
  }
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(r[0].id, 0x123u);
  EXPECT_EQ(r[0].len, 8);
  EXPECT_EQ(r[0].data[7], 7);
  EXPECT_GT(r[0].stamp, 0);
  EXPECT_EQ(r[1].id, 0x456u);
  EXPECT_EQ(r[1].len, 64);
  EXPECT_TRUE(r[1].flags & hal::can_flag::fd);
  EXPECT_TRUE(r[1].flags & hal::can_flag::brs);
  EXPECT_EQ(r[1].data[63], 0xA0 + 63);
  ASSERT_EQ(filtered.wait_readable(100'000'000), hal::CanStatus::ok);
  ASSERT_EQ(filtered.receive(r, 8, n), hal::CanStatus::ok);
  ASSERT_EQ(n, 1u);  // the kernel filter let only 0x123 through
  EXPECT_EQ(r[0].id, 0x123u);
  // An FD frame on a classic socket is refused with a typed status, not sent.
  hal::SocketCan classic;
  open_socket(classic, false);
  EXPECT_EQ(classic.send(&f[1], 1, sent), hal::CanStatus::invalid_frame);
  EXPECT_EQ(sent, 0u);
  hal::SocketCan none;
  hal::SocketCanConfig bad{};
  bad.interface = "nosuchcan0";
  EXPECT_EQ(none.open(bad), hal::CanStatus::no_such_interface);
  EXPECT_EQ(none.send(f, 1, sent), hal::CanStatus::not_open);
}

TEST(SocketCan, CandumpSeesWhatTheMasterSends) {
  REQUIRE_VCAN();
  const char* log = "/tmp/retro_candump.log";
  // -r: a large socket receive buffer, so candump (slow under TCG) loses nothing.
  const pid_t dump = spawn({"candump", "-L", "-r", "8000000", kIf}, log);
  ASSERT_GT(dump, 0);
  {  // Wait until candump is really capturing: a marker frame must show up in its log.
    hal::SocketCan marker_sock;
    open_socket(marker_sock, false);
    hal::CanFrame marker{};
    marker.id = 0x7FF;
    marker.len = 2;
    marker.data[0] = 0xCA;
    marker.data[1] = 0xFE;
    bool seen = false;
    for (int k = 0; k < 200 && !seen; ++k) {
      std::size_t sent = 0;
      (void)marker_sock.send(&marker, 1, sent);
      usleep(50'000);
      std::ifstream probe(log);
      std::stringstream ss;
      ss << probe.rdbuf();
      seen = ss.str().find("7FF#CAFE") != std::string::npos;
    }
    ASSERT_TRUE(seen) << "candump did not start";
  }
  std::uint64_t syncs = 0;
  {
    VcanRig r;
    r.pace_us = 300;
    ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position)) << to_string(r.master.trip_reason());
    for (int k = 0; k < 100; ++k) r.step();
    EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
    syncs = r.master.counters().cycles;
  }
  usleep(300'000);
  kill(dump, SIGINT);
  int st = 0;
  waitpid(dump, &st, 0);
  std::ifstream in(log);
  std::string line;
  std::vector<std::string> frames;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string stamp, dev, frame;
    ls >> stamp >> dev >> frame;
    if (dev == kIf) frames.push_back(frame);
    if (frame == "7FF#CAFE") frames.clear();  // keep what follows the last marker
  }
  ASSERT_GT(frames.size(), 100u);
  auto count = [&](const std::string& f) { return std::count(frames.begin(), frames.end(), f); };
  auto count_prefix = [&](const std::string& p, std::size_t len) {
    return std::count_if(frames.begin(), frames.end(),
                         [&](const std::string& f) { return f.rfind(p, 0) == 0 && f.size() == p.size() + 2 * len; });
  };
  EXPECT_EQ(frames.front(), "000#8200");              // NMT reset communication, all nodes
  EXPECT_EQ(count("000#0100"), 1);                    // NMT start, all nodes
  EXPECT_EQ(count("601#4008100000000000"), 1);        // SDO upload 0x1008:00 (device name)
  EXPECT_EQ(count("607#2B1710000A000000"), 1);        // SDO download 0x1017:00 = 10 ms
  EXPECT_EQ(count("603#2300160110004060"), 1);        // 0x1600:01 = 0x60400010 (controlword mapped)
  EXPECT_EQ(count("603#2F00160003000000"), 1);        // 0x1600:00 = 3 entries
  EXPECT_EQ(count("705#00"), 2);                      // boot-up: power-on and after the NMT reset
  EXPECT_GE(count("080#"), 90);                       // SYNC, no counter
  EXPECT_LE(static_cast<std::uint64_t>(count("080#")), syncs);
  EXPECT_GE(count_prefix("201#0F0008", 4), 90);       // RPDO1: controlword 0x000F, mode 8, target (4 bytes)
  EXPECT_GE(count_prefix("181#37", 6), 50);           // TPDO1 from the drive: statusword 0x..37 (enabled), 7 bytes
  std::printf("[ info ] candump captured %zu frames\n", frames.size());
}

TEST(SocketCan, SevenDrivesTrackInPositionAndTorqueModeOverVcan) {
  REQUIRE_VCAN();
  VcanRig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position)) << to_string(r.master.trip_reason());
  // Bus load: count every frame on the bus with a third socket over 1000 cycles.
  hal::SocketCan counter;
  open_socket(counter);
  hal::ArmCommand c{};
  c.mode = hal::ControlMode::position;
  double max_err = 0;
  std::uint64_t frames = 0, bits = 0, bits_worst = 0;
  hal::CanFrame buf[256];
  for (int k = 0; k < 1000; ++k) {
    for (int i = 0; i < 7; ++i) c.value[i] = 0.1 * (i + 1) * (1.0 - std::cos(2e-3 * k)) / 7.0;
    r.master.cycle_input(r.t);
    ASSERT_NE(r.master.write(c), hal::Status::not_ready);
    r.master.cycle_output(r.t);
    (void)r.drive_sock.wait_readable(2'000'000);
    r.drives.poll(r.t);
    (void)r.master_sock.wait_readable(2'000'000);
    r.t += kPeriod;
    for (int i = 0; i < 7; ++i)
      max_err = std::max(max_err, std::fabs(r.drives.drive(i).measurement().q - c.value[i]) /
                                      test::test_axis(i).units.rad_per_increment());
    std::size_t n = 0;
    (void)counter.receive(buf, 256, n);
    for (std::size_t j = 0; j < n; ++j) {
      ++frames;
      bits += hal::classic_frame_bits(buf[j].len, false);
      bits_worst += hal::classic_frame_bits(buf[j].len, true);
    }
  }
  EXPECT_LE(max_err, 0.5 + 1e-6);
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
  std::printf("[ info ] measured on vcan0: %.2f frames/cycle, %.0f bits/cycle (worst-case stuffing %.0f): "
              "at 1 kHz %.1f %% (%.1f %%) of a 1 Mbit/s classic CAN bus\n",
              frames / 1000.0, bits / 1000.0, bits_worst / 1000.0, bits / 1000.0 * 1e3 / 1e6 * 100,
              bits_worst / 1000.0 * 1e3 / 1e6 * 100);
  EXPECT_NEAR(frames / 1000.0, 22.0, 1.0);  // SYNC + 7 RPDO + 14 TPDO per cycle (+ heartbeats)
  // Torque mode: re-map through pre-operational, then quantised torque targets.
  ASSERT_EQ(r.master.disable(), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::disabled; }, 50), 50);
  ASSERT_EQ(r.master.enable(hal::ControlMode::torque), hal::Status::ok);
  ASSERT_LE(r.run_until([&] { return r.master.state() == hal::ArmState::enabled; }, 500), 500)
      << to_string(r.master.trip_reason());
  c.mode = hal::ControlMode::torque;
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 7; ++i) c.value[i] = 0.05 * (i + 1);
    r.master.cycle_input(r.t);
    (void)r.master.write(c);
    r.master.cycle_output(r.t);
    (void)r.drive_sock.wait_readable(2'000'000);
    r.drives.poll(r.t);
    (void)r.master_sock.wait_readable(2'000'000);
    r.t += kPeriod;
  }
  for (int i = 0; i < 7; ++i) {
    const double q = test::test_axis(i).units.joint_Nm_per_mille();
    EXPECT_NEAR(r.drives.drive(i).target_torque() * q, c.value[i], 0.5 * q + 1e-9) << i;
  }
}

namespace {
void expect_trip_then_safe(VcanRig& r, hal::TripReason why) {
  const int quick = test::test_master_config().quick_stop_cycles;
  ASSERT_LE(r.run_until([&] { return r.master.trip_reason() != hal::TripReason::none; }, 20), 20) << "no trip";
  EXPECT_EQ(r.master.trip_reason(), why) << to_string(r.master.trip_reason());
  EXPECT_LE(r.run_until([&] { return r.master.safe_state_reached(); }, quick + 3), quick + 3);
  EXPECT_EQ(r.master.state(), hal::ArmState::fault);
  for (int i = 0; i < 7; ++i) {
    const auto p = r.drives.drive(i).power();
    EXPECT_TRUE(p != ds::PowerState::operation_enabled && p != ds::PowerState::quick_stop_active) << i;
  }
}
}  // namespace

TEST(SocketCan, CanFdLayoutOverVcan) {
  REQUIRE_VCAN();
  VcanRig r(true);
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position)) << to_string(r.master.trip_reason());
  hal::SocketCan counter;
  open_socket(counter);
  std::uint64_t frames = 0, fd_frames = 0;
  double seconds = 0;
  hal::CanFrame buf[256];
  for (int k = 0; k < 500; ++k) {
    r.step();
    std::size_t n = 0;
    (void)counter.receive(buf, 256, n);
    for (std::size_t j = 0; j < n; ++j) {
      ++frames;
      const bool fd = buf[j].flags & hal::can_flag::fd;
      fd_frames += fd;
      seconds += fd ? hal::fd_frame_seconds(buf[j].len, 1e6, 5e6, (buf[j].flags & hal::can_flag::brs) != 0, false)
                    : hal::classic_frame_seconds(buf[j].len, 1e6, false);
    }
  }
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
  EXPECT_EQ(r.master.state(), hal::ArmState::enabled);
  EXPECT_NEAR(fd_frames / 500.0, 14.0, 0.5);  // 7 RPDO + 7 TPDO per cycle as FD frames with BRS
  std::printf("[ info ] CAN FD layout measured on vcan0: %.2f frames/cycle, %.1f us/cycle on the wire at 1/5 Mbit/s "
              "= %.1f %% at 1 kHz\n", frames / 500.0, seconds / 500.0 * 1e6, seconds / 500.0 * 1e3 * 100);
}

TEST(SocketCan, CansendWrongLengthPdoTrips) {
  REQUIRE_VCAN();
  VcanRig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  // Harmless unknown frames first: an extended frame, an RTR, an LSS frame (a foreign SYNC trips:
  // CanopenMasterSafety.SecondMasterOnTheBusTrips).
  ASSERT_EQ(run("cansend vcan0 12345678#00 && cansend vcan0 7E5#R && cansend vcan0 7E4#0102"), 0);
  for (int k = 0; k < 5; ++k) r.step();
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::none);
  EXPECT_GE(r.master.counters().unknown_frames, 3u);
  ASSERT_EQ(run("cansend vcan0 183#3702"), 0);  // TPDO1 of node 3 with 2 bytes instead of 7
  expect_trip_then_safe(r, hal::TripReason::wrong_length);
  EXPECT_EQ(r.master.trip_axis(), 2);
}

TEST(SocketCan, CangenUnknownCobIdFloodTrips) {
  REQUIRE_VCAN();
  VcanRig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  ASSERT_EQ(run("cangen vcan0 -I 7E5 -L 8 -g 0 -n 400"), 0);
  expect_trip_then_safe(r, hal::TripReason::unknown_flood);
}

TEST(SocketCan, CansendBusOffErrorFrameTrips) {
  REQUIRE_VCAN();
  VcanRig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  // 8 hex digits with CAN_ERR_FLAG (0x20000000): cansend sends an error frame; class 0x40 = bus-off.
  ASSERT_EQ(run("cansend vcan0 20000040#0000000000000000"), 0);
  expect_trip_then_safe(r, hal::TripReason::bus_off);
  EXPECT_TRUE(r.master.last_bus_error().bus_off);
}

TEST(SocketCan, CansendEmcyAndDriveFaultTrip) {
  REQUIRE_VCAN();
  VcanRig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  r.drives.inject_fault(5, 0x3210);  // DC link over-voltage: EMCY + statusword fault from the drive
  expect_trip_then_safe(r, hal::TripReason::emcy);
  EXPECT_EQ(r.drives.drive(5).power(), ds::PowerState::fault);
  hal::JointState js{};
  EXPECT_EQ(r.master.read(js), hal::Status::fault);
  EXPECT_EQ(js.error_code[5], 0x3210);
}

TEST(SocketCan, HeartbeatLossTrips) {
  REQUIRE_VCAN();
  VcanRig r;
  ASSERT_TRUE(r.boot_and_enable(hal::ControlMode::position));
  r.drives.drive(0).set_heartbeat_enabled(false);
  const int n = r.run_until([&] { return r.master.trip_reason() != hal::TripReason::none; }, 100);
  ASSERT_LE(n, 100);
  EXPECT_EQ(r.master.trip_reason(), hal::TripReason::heartbeat_lost);
  EXPECT_LE(r.run_until([&] { return r.master.safe_state_reached(); }, 60), 60);
}

// The lockstep link (sim_hal/drives/socketcan_lockstep_link.hpp, the bus of `retro sim --can-interface`)
// when frames are lost: the master end sends far more frames than the drive socket's receive queue holds
// (~200 KB), so the kernel drops the rest. The drive end must not hang waiting for them: it reads what
// arrived, waits once (the configured 50 ms), counts a timeout and returns; the kernel's drop count
// (SO_RXQ_OVFL, delivered with the next frame that gets through) appears in dropped(), and every frame
// sent is either received or counted as dropped.
TEST(SocketCan, LockstepLinkReportsKernelDropsAndNeverHangs) {
  REQUIRE_VCAN();
  sim::SocketCanLockstepLink link;
  sim::SocketCanLinkConfig lc{};
  lc.interface = kIf;
  lc.wait_timeout = 50'000'000;
  ASSERT_EQ(link.open(lc), hal::CanStatus::ok);
  constexpr std::size_t kSent = 3000;
  std::vector<hal::CanFrame> frames(kSent);
  for (std::size_t i = 0; i < kSent; ++i) {
    frames[i].id = 0x181;
    frames[i].len = 8;
    frames[i].data[0] = static_cast<std::uint8_t>(i);
  }
  std::size_t sent = 0;
  for (int tries = 0; sent < kSent && tries < 1000; ++tries) {
    std::size_t n = 0;
    const hal::CanStatus st = link.master_end().send(frames.data() + sent, kSent - sent, n);
    sent += n;
    ASSERT_TRUE(st == hal::CanStatus::ok || st == hal::CanStatus::would_block) << to_string(st);
  }
  ASSERT_EQ(sent, kSent);
  std::vector<hal::CanFrame> in(256);
  std::size_t received = 0;
  auto drain = [&] {
    for (;;) {
      std::size_t n = 0;
      ASSERT_EQ(link.drive_end().receive(in.data(), in.size(), n), hal::CanStatus::ok);
      received += n;
      if (n < in.size()) return;  // the receive ended: everything in, or a timed-out wait
    }
  };
  drain();
  EXPECT_LT(received, kSent) << "the receive queue held every frame: raise kSent";
  EXPECT_EQ(link.timeouts(), 1u);
  // One more frame after the overflow carries the kernel's drop counter.
  std::size_t n = 0;
  ASSERT_EQ(link.master_end().send(frames.data(), 1, n), hal::CanStatus::ok);
  drain();
  std::printf("[ info ] lockstep link: %zu frames sent, %zu received, %llu dropped by the kernel, %llu timed-out "
              "waits\n", kSent + 1, received, static_cast<unsigned long long>(link.dropped()),
              static_cast<unsigned long long>(link.timeouts()));
  EXPECT_EQ(received + link.dropped(), kSent + 1);
  EXPECT_EQ(link.timeouts(), 2u);  // still waiting for the dropped ones: bounded again
  EXPECT_EQ(link.tally().frames, kSent + 1);
}
