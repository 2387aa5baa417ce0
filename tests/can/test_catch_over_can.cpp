// The deployment HAL end to end: the full simulated catch over CAN. The catching controller of
// `retro sim` drives the CANopen master (hal::CanopenMaster, run as CanopenCycleTask) over the in-memory
// bus to seven simulated CiA 402 drives whose joints are the CVODE plant (retro::sim::CanLockstepArm), in
// cyclic synchronous position (CSP) and torque (CST) mode, and each run is compared with the direct run of
// the same controller on the same plant (the lockstep runner's SimArm): default throw, same seed.
//
// What differs between the two runs (nothing here is about wall-clock time):
//  * the start: the master's start-up (NMT reset, boot-up of all seven drives, SDO configuration, NMT
//    start) and the CiA 402 power sequence take 35 cycles in which the plant is braked. The direct run is
//    given the same start (SimArm enable delay = the cycles the CAN run needed) so that both controllers
//    tick on the same grid; the arm stands still until the throw (0.1 s) either way. The drives' brakes
//    open one SYNC after operation enabled (CanLockstepConfig::brake_release_syncs = 1), so the first
//    target the plant acts on is the controller's. Without that, the master's hold target (the measured
//    position / 0 N m; it cannot send the controller's command before it has seen the statusword) acts
//    for one period: measured 1.8e-5 rad during the catch in CSP (8.5e-3 rad in the retreat) and
//    3.4e-3 rad in CST. That is a start-up effect of the PDO pipeline, not of the cyclic exchange, which
//    has no extra delay (command written at t_k acts over (t_k, t_k+1], measurement = state at t_k);
//  * the joint sensor: the drives report position in increments (1.20e-7 rad at joints 1-4, 2.40e-7 rad
//    at 5-7), velocity in increments/s, torque in per mille, without noise; the direct run here uses the
//    same kind of sensor (1.20e-7 rad encoder quantum, no velocity or torque noise). The random stream
//    still draws the same normals, so the camera frames are identical;
//  * the command: rounded to the increment (CSP) or to the per-mille torque quantum, 0.087 N m at joints
//    1-4 and 0.012 N m at 5-7 (CST).
// Tolerances (derived in check_* below, measured figures in docs/hal.md):
//  * CSP: 100 position increments of the coarser axes (2.4e-5 rad) up to the retreat. The runs see
//    positions that differ by at most one increment per tick; the plan's feedback and its re-plans from
//    measured states carry that on (measured: 3.9e-6 rad, 16 increments). One cycle of timing error would
//    show as |qd| x 1 ms, ~1e-3 rad, forty times the tolerance.
//  * CST: the rounding is a torque disturbance of at most half a quantum, delta_j, on each joint. Under the
//    controller's computed-torque law the joint error obeys e'' + kd e' + kp e = (M^-1 d)_i, critically
//    damped (kd = 2 sqrt(kp)), whose impulse response is non-negative, so |e_i| <= sup_t sum_j
//    |M^-1(q)|_ij delta_j / kp_i along the path (a factor 2 for the model effects the linear argument
//    leaves out). Asserted over the catch (up to the retreat); in the retreat joint 6's command runs at the
//    controller's velocity limit after ~2.0 s in both runs (a saturated loop, outside the linear bound):
//    printed, not asserted. The CSP retreat (a quintic from the commanded state) differs too, through
//    the limiter's bang-bang chase of the reference, so CSP too is asserted up to the retreat.
//  * miss distance: |d miss| <= 3 max |d tcp| (the TCP positions and one tick of their motion, which the
//    sub-tick closest approach uses).
//
// CatchOverSocketCan runs the same two catches over a kernel CAN interface, vcan0 (the master and the
// drives on two SocketCAN sockets, retro::sim::SocketCanLockstepLink), in the QEMU VM of tests/vm
// (`ctest -L vm`); without vcan0 it skips. Every check above applies, and more: the frames are the same
// frames in the same order as on the in-memory bus, so the run must be bit-identical to the in-memory run
// (every tick's joint state, command and controller state), with nothing dropped or waited for in vain.
#include <gtest/gtest.h>
#include <net/if.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "retro/model/dynamics.hpp"
#include "retro/model/panda.hpp"
#include "retro/sim/drives/can_lockstep_arm.hpp"
#include "retro_tools/catch_sim.hpp"

using namespace retro;

namespace {

constexpr double kPeriod = 1e-3;

struct Run {
  tools::ThrowSummary summary;
  std::vector<tools::TraceRow> trace;
};

tools::CatchConfig matched_config(control::CommandInterface iface, int enable_delay_ticks) {
  tools::CatchConfig cfg = tools::default_catch_config();
  cfg.controller.command_interface = iface;
  cfg.sim.joints.encoder_counts_per_rev = 524288.0 * 100.0;  // the drives' position quantum at joints 1-4
  cfg.sim.joints.velocity_noise_std_radps = 0.0;
  cfg.sim.joints.torque_noise_std_nm = 0.0;
  cfg.sim.joints.enable_delay_ticks = enable_delay_ticks;
  return cfg;
}

constexpr const char* kVcan = "vcan0";

Run run(control::CommandInterface iface, tools::ArmBackend backend, int enable_delay_ticks = 1, bool fd = false) {
  const tools::CatchConfig cfg = matched_config(iface, enable_delay_ticks);
  tools::ArmRoute route(backend);
  route.can_interface = kVcan;
  route.can_fd = fd;
  Run r;
  r.summary = tools::run_catch(cfg, cfg.default_throw, cfg.seed, cfg.controller.method, "default", &r.trace, route);
  return r;
}

// Ticks on which two runs differ in time, state, joint state, command, TCP or ball (0: bit-identical).
std::size_t differing_ticks(const Run& a_run, const Run& b_run) {
  EXPECT_EQ(a_run.trace.size(), b_run.trace.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < std::min(a_run.trace.size(), b_run.trace.size()); ++i) {
    const tools::TraceRow& a = a_run.trace[i];
    const tools::TraceRow& b = b_run.trace[i];
    const bool same = a.t_s == b.t_s && a.state == b.state && a.q == b.q && a.q_cmd == b.q_cmd && a.ball == b.ball &&
                      a.cmd == b.cmd && a.tcp == b.tcp;
    if (!same && differing++ == 0) ADD_FAILURE() << "first differing tick at t = " << a.t_s << " s";
  }
  return differing;
}

struct Comparison {
  double max_dq = 0, t_max_dq = 0;  // max |q_can - q_direct| over joints and common ticks in [t_from, t_to], rad
  double max_dq_after = 0;          // the same after t_to (the retreat)
  double max_dtcp = 0;              // max |tcp_can - tcp_direct| in [t_from, t_to], m
  std::size_t common = 0;
  std::size_t state_mismatches = 0; // ticks where the controller states differ, but for the below
  std::size_t plan_completion_mismatches = 0;  // ticks where one run still plans and the other executes
  bool finite = true;
};

Comparison compare(const Run& direct, const Run& can, double t_from, double t_to) {
  Comparison c;
  std::map<long long, const tools::TraceRow*> by_tick;
  for (const auto& r : direct.trace) {
    by_tick[std::llround(r.t_s / kPeriod)] = &r;
    c.finite = c.finite && r.q.allFinite() && r.q_cmd.allFinite() && r.tcp.allFinite();
  }
  for (const auto& r : can.trace) {
    c.finite = c.finite && r.q.allFinite() && r.q_cmd.allFinite() && r.tcp.allFinite();
    const auto it = by_tick.find(std::llround(r.t_s / kPeriod));
    if (it == by_tick.end()) continue;
    ++c.common;
    const tools::TraceRow& d = *it->second;
    if (r.state != d.state) {
      // The first plan may complete a slice earlier or later: the DDP starts from the measured joint
      // state, which the drives quantise, and its iteration count can differ by one.
      const int planning = static_cast<int>(control::ControllerState::planning);
      const int executing = static_cast<int>(control::ControllerState::executing);
      const bool plan_completion = (r.state == planning && d.state == executing) ||
                                   (r.state == executing && d.state == planning);
      ++(plan_completion ? c.plan_completion_mismatches : c.state_mismatches);
    }
    if (r.t_s < t_from - 1e-9) continue;
    const double dq = (r.q - d.q).cwiseAbs().maxCoeff();
    if (r.t_s > t_to + 1e-9) {
      c.max_dq_after = std::max(c.max_dq_after, dq);
      continue;
    }
    if (dq > c.max_dq) {
      c.max_dq = dq;
      c.t_max_dq = r.t_s;
    }
    c.max_dtcp = std::max(c.max_dtcp, (r.tcp - d.tcp).norm());
  }
  return c;
}

// First tick of the retreat (the end of the catch window), or the last tick.
double retreat_start(const Run& r) {
  for (const auto& row : r.trace)
    if (row.state == static_cast<int>(control::ControllerState::retreating)) return row.t_s;
  return r.trace.empty() ? 0.0 : r.trace.back().t_s;
}

// The CST bound: 2 max_t max_i sum_j |M^-1(q(t))|_ij delta_j / kp_i along the direct run's path in [t_from, t_to].
double cst_bound(const Run& direct, const tools::CatchConfig& cfg, const sim::CanLockstepConfig& units, double t_from,
                 double t_to) {
  const model::ArmModel<double> arm = model::make_panda<double>();
  model::ArmData<double> data{};
  Eigen::Matrix<double, 7, 1> delta;
  for (int j = 0; j < 7; ++j) delta(j) = 0.5 * units.master.axes[static_cast<std::size_t>(j)].units.joint_Nm_per_mille();
  double bound = 0;
  for (const auto& r : direct.trace) {
    if (r.t_s < t_from || r.t_s > t_to) continue;
    Eigen::Matrix<double, 7, 7> m;
    if (model::crba(arm, data, r.q, m) != model::ModelStatus::ok) return 0.0;
    const Eigen::Matrix<double, 7, 7> minv = m.inverse().cwiseAbs();
    const Eigen::Matrix<double, 7, 1> a = minv * delta;
    for (int i = 0; i < 7; ++i) bound = std::max(bound, a(i) / cfg.controller.tracking.kp(i));
  }
  return 2.0 * bound;
}

// The catch over CAN (in-memory bus or vcan0) against the direct run; returns the CAN run.
Run check(control::CommandInterface iface, tools::ArmBackend backend) {
  const bool torque = iface == control::CommandInterface::torque;
  const bool socket = backend == tools::ArmBackend::socketcan;
  const char* name = torque ? (socket ? "CST over vcan0" : "CST") : (socket ? "CSP over vcan0" : "CSP");
  Run can = run(iface, backend);
  EXPECT_TRUE(can.summary.can.has_value()) << can.summary.status;
  if (!can.summary.can) return can;
  const tools::CanSummary& c = *can.summary.can;
  EXPECT_GT(c.enabled_at_s, 0.0);
  if (c.enabled_at_s <= 0.0) return can;
  const int start_ticks = static_cast<int>(std::llround(c.enabled_at_s / kPeriod));
  const Run direct = run(iface, tools::ArmBackend::direct, start_ticks);
  // SimArm enabled after one tick (printed and checked in-memory only: the VM runs under TCG, ~200x slower)
  const Run direct_default = socket ? Run{} : run(iface, tools::ArmBackend::direct);
  const double t_retreat = retreat_start(direct);
  // Both modes are asserted up to the retreat: there the position limiter chases the retreat reference
  // bang-bang at the acceleration limit (a known limiter behaviour, docs/controller.md), which amplifies
  // one-increment differences; the retreat difference is printed ("after").
  const double t_end = t_retreat;
  const Comparison d = compare(direct, can, c.enabled_at_s, t_end);
  const sim::CanLockstepConfig units = sim::panda_can_config(sim::Plant{}, hal::ControlMode::torque, 1'000'000);
  const double q_quantum = units.master.axes[6].units.rad_per_increment();  // the coarser axes (5-7)
  const double tol_q = torque ? cst_bound(direct, matched_config(iface, start_ticks), units, c.enabled_at_s, t_end)
                              : 100.0 * q_quantum;
  const double dmiss = std::fabs(can.summary.miss_distance_m - direct.summary.miss_distance_m);
  std::printf("[ info ] %s: direct %s miss %.4f mm (default start: %.4f mm), CAN %s miss %.4f mm, |d miss| %.3g mm; "
              "enabled at %.3f s; max |dq| %.3g rad at %.3f s (tolerance %.3g rad, %s), %.3g rad after; "
              "max |d tcp| %.3g mm; %llu frames, %.2f per cycle enabled, bus load %.1f %% (%.1f %% worst case), "
              "limited %llu, dropped %llu, timeouts %llu (%s)\n",
              name, direct.summary.caught ? "caught" : "missed", direct.summary.miss_distance_m * 1e3,
              direct_default.summary.miss_distance_m * 1e3, can.summary.caught ? "caught" : "missed",
              can.summary.miss_distance_m * 1e3, dmiss * 1e3, c.enabled_at_s, d.max_dq, d.t_max_dq, tol_q,
              "until the retreat", d.max_dq_after, d.max_dtcp * 1e3,
              static_cast<unsigned long long>(c.frames), c.frames_per_cycle, 100 * c.bus_load, 100 * c.bus_load_worst,
              static_cast<unsigned long long>(c.limited_commands), static_cast<unsigned long long>(c.dropped),
              static_cast<unsigned long long>(c.timeouts), c.transport.c_str());

  // The drives came up: boot-up to operation enabled, before the throw, in the mode of the controller.
  EXPECT_TRUE(c.operation_enabled);
  EXPECT_LT(c.enabled_at_s, 0.1);
  EXPECT_EQ(c.mode, torque ? "cst" : "csp");
  EXPECT_EQ(c.transport, socket ? std::string("socketcan:") + kVcan : std::string("memory"));
  // No trip, nothing lost, late or malformed; every command passed the master unshaped and accepted.
  EXPECT_EQ(c.trips, 0u);
  EXPECT_EQ(c.trip_reason, "none");
  EXPECT_EQ(c.dropped, 0u);
  EXPECT_EQ(c.timeouts, 0u);
  EXPECT_EQ(c.malformed_frames, 0u);
  EXPECT_EQ(c.missed_syncs, 0u);
  EXPECT_EQ(c.rejected_commands, 0u);
  EXPECT_EQ(c.limited_commands, 0u);
  EXPECT_GT(c.frames_per_cycle, 21.0);  // SYNC + 7 RPDO1 + 7 TPDO1 + 7 TPDO2 (+ heartbeats)
  // The same outcome: caught, the same end, every controller state on the same tick.
  EXPECT_TRUE(direct.summary.caught);
  if (!socket) {
    EXPECT_TRUE(direct_default.summary.caught);
  }
  EXPECT_TRUE(can.summary.caught);
  EXPECT_EQ(can.summary.status, direct.summary.status);
  EXPECT_EQ(can.summary.controller_state, direct.summary.controller_state);
  EXPECT_EQ(can.summary.adjustments, direct.summary.adjustments);
  EXPECT_EQ(can.summary.replans, direct.summary.replans);
  EXPECT_EQ(d.state_mismatches, 0u);
  EXPECT_LE(d.plan_completion_mismatches, 4u);  // at most two planning slices of two ticks
  EXPECT_EQ(d.common, can.trace.size());
  EXPECT_GT(d.common, 2000u);
  // No NaN anywhere.
  EXPECT_TRUE(d.finite);
  EXPECT_TRUE(std::isfinite(can.summary.miss_distance_m));
  // Joint trajectories and miss distance within the quantisation bounds (see the top of the file).
  EXPECT_GT(tol_q, 0.0);
  EXPECT_LE(d.max_dq, tol_q);
  EXPECT_LE(dmiss, 3.0 * d.max_dtcp + 1e-9);
  return can;
}

// Over vcan0: the checks against the direct run, then bit identity with the in-memory bus.
void check_socketcan(control::CommandInterface iface) {
  if (::if_nametoindex(kVcan) == 0) GTEST_SKIP() << "no vcan0 (runs in the QEMU VM: ctest -L vm)";
  const Run sock = check(iface, tools::ArmBackend::socketcan);
  const Run mem = run(iface, tools::ArmBackend::can);
  ASSERT_TRUE(sock.summary.can.has_value());
  ASSERT_TRUE(mem.summary.can.has_value());
  const std::size_t differing = differing_ticks(sock, mem);
  EXPECT_EQ(differing, 0u);
  EXPECT_EQ(sock.summary.miss_distance_m, mem.summary.miss_distance_m);
  EXPECT_EQ(sock.summary.status, mem.summary.status);
  EXPECT_EQ(sock.summary.can->frames, mem.summary.can->frames);
  EXPECT_EQ(sock.summary.can->payload_bytes, mem.summary.can->payload_bytes);
  EXPECT_EQ(sock.summary.can->bus_load, mem.summary.can->bus_load);
  std::printf("[ info ] %s over vcan0: %zu ticks bit-identical to the in-memory bus, %llu frames through the kernel\n",
              iface == control::CommandInterface::torque ? "CST" : "CSP", sock.trace.size() - differing,
              static_cast<unsigned long long>(sock.summary.can->frames));
}

// The CAN FD PDO layout (CanopenMasterConfig::fd: TPDO1 carries position, velocity and torque in one
// 16-byte frame with BRS, TPDO2 off) carries the same values, so the catch is bit-identical to the
// classic layout's, in fewer frames and within one bus: 1 Mbit/s arbitration, 5 Mbit/s data.
void check_fd_layout(control::CommandInterface iface) {
  const Run classic = run(iface, tools::ArmBackend::can);
  const Run fd = run(iface, tools::ArmBackend::can, 1, true);
  ASSERT_TRUE(classic.summary.can.has_value());
  ASSERT_TRUE(fd.summary.can.has_value());
  const tools::CanSummary& c = *fd.summary.can;
  std::printf("[ info ] %s, CAN FD layout: %s miss %.4f mm (classic %.4f mm); %.2f frames per cycle enabled (classic "
              "%.2f), bus load %.1f %% at 1/5 Mbit/s (%.1f %% worst case; classic %.1f %% at 1 Mbit/s)\n",
              iface == control::CommandInterface::torque ? "CST" : "CSP", fd.summary.caught ? "caught" : "missed",
              fd.summary.miss_distance_m * 1e3, classic.summary.miss_distance_m * 1e3, c.frames_per_cycle,
              classic.summary.can->frames_per_cycle, 100 * c.bus_load, 100 * c.bus_load_worst,
              100 * classic.summary.can->bus_load);
  EXPECT_TRUE(c.fd);
  EXPECT_TRUE(c.operation_enabled);
  EXPECT_EQ(c.trips, 0u);
  EXPECT_EQ(c.dropped, 0u);
  EXPECT_EQ(c.malformed_frames, 0u);
  EXPECT_EQ(c.missed_syncs, 0u);
  EXPECT_TRUE(fd.summary.caught);
  EXPECT_EQ(differing_ticks(fd, classic), 0u);
  EXPECT_EQ(fd.summary.miss_distance_m, classic.summary.miss_distance_m);
  // SYNC + 7 RPDO1 + 7 TPDO1 (+ heartbeats) instead of 22.7; one bus carries it at 1 kHz.
  EXPECT_LT(c.frames_per_cycle, 16.0);
  EXPECT_GT(c.frames_per_cycle, 15.0);
  EXPECT_LT(c.bus_load_worst, 1.0);
  EXPECT_GT(classic.summary.can->bus_load, 1.0);
}

}  // namespace

TEST(CatchOverCan, PositionModeCatchMatchesTheDirectRun) {
  check(control::CommandInterface::position, tools::ArmBackend::can);
}

TEST(CatchOverCan, TorqueModeCatchMatchesTheDirectRun) { check(control::CommandInterface::torque, tools::ArmBackend::can); }

TEST(CatchOverCan, FdLayoutPositionModeCatchIsBitIdenticalToTheClassicLayout) {
  check_fd_layout(control::CommandInterface::position);
}

TEST(CatchOverCan, FdLayoutTorqueModeCatchIsBitIdenticalToTheClassicLayout) {
  check_fd_layout(control::CommandInterface::torque);
}

TEST(CatchOverSocketCan, PositionModeCatchOverVcanMatchesTheDirectRunAndTheInMemoryBus) {
  check_socketcan(control::CommandInterface::position);
}

TEST(CatchOverSocketCan, TorqueModeCatchOverVcanMatchesTheDirectRunAndTheInMemoryBus) {
  check_socketcan(control::CommandInterface::torque);
}
