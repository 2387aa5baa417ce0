#pragma once
// CANopen master for seven CiA 402 drives, implementing the HAL arm contract.
//
// Per cycle (one control period), driven by the executor through CanopenCycleTask (or by hand):
//   cycle_input(now)   receive a bounded batch; TPDOs, heartbeats, EMCY, SDO answers, error frames;
//                      start-up sequencing; safety checks
//   ... the controller reads() and write()s the arm ...
//   cycle_output(now)  controlwords and shaped targets in RPDO1 of every axis, then SYNC
//
// Start-up (start()): NMT reset communication -> boot-up heartbeats of all axes -> per axis over SDO:
// read the device name 0x1008 (segmented upload), heartbeat producer time 0x1017, RPDO1/TPDO1/TPDO2
// communication and mapping (0x1400/0x1600, 0x1800/0x1A00, 0x1801/0x1A01) and the mode 0x6060 ->
// NMT start -> operational heartbeats. enable(mode) re-maps RPDO1 through pre-operational when the mode
// differs from the mapped one, then runs the CiA 402 power state machine of every axis to operation
// enabled. A mode change is refused (not_ready) while any axis is still powered (operation enabled or
// quick stop active): call disable() and wait for ArmState::disabled first, because in pre-operational
// no SYNC runs and a powered drive's SYNC watchdog would quick-stop it.
//
// PDO layout (classic CAN):  RPDO1 0x200+n: controlword u16, modes of operation i8, target
//   (0x607A i32 | 0x60FF i32 | 0x6071 i16);  TPDO1 0x180+n: statusword u16, mode display i8, position
//   actual i32;  TPDO2 0x280+n: velocity actual i32, torque actual i16. With fd = true, TPDO1 carries
//   all five (13 bytes in a 16-byte FD frame) and TPDO2 is disabled.
//
// Safety (documented safe state): a drive fault (statusword or EMCY), heartbeat loss, bus-off or
// error-passive, a PDO of the wrong length from a configured node, an unknown-COB-ID flood, a receive
// overload, TPDOs missing for stale_limit_cycles, missed SYNC windows or failed sends trip the arm:
// every axis gets quick stop (controlword 0x0002) for quick_stop_cycles, then disable voltage (0x0000).
// The arm state is fault until disable() (which also resets drive faults); trip_reason() says why.
// Detection is within one cycle of the event (heartbeat: heartbeat_timeout), the safe state is reached
// within quick_stop_cycles + 1 further cycles. Commands are shaped by CommandLimiter (rate, acceleration,
// jerk, value limits per mode) before they reach the drives.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/arm.hpp"
#include "retro/hal/linux/axis_units.hpp"
#include "retro/hal/linux/can_transport.hpp"
#include "retro/hal/linux/canopen.hpp"
#include "retro/hal/linux/cia402.hpp"
#include "retro/hal/linux/command_limiter.hpp"
#include "retro/hal/linux/sdo_transfer.hpp"
#include "retro/hal/periodic_task.hpp"

namespace retro::hal {

struct AxisConfig {
  std::uint8_t node = 0;  // CANopen node id 1..127
  AxisUnits units{};
  LimiterSettings position{};  // rad: value = joint range, rate = qd_max, accel = qdd_max, jerk = jerk_max
  LimiterSettings velocity{};  // rad/s: value = qd_max, rate = qdd_max, accel = jerk_max
  LimiterSettings torque{};    // N m: value = tau_max, rate = dtau_max
};

struct CanopenMasterConfig {
  std::array<AxisConfig, kArmJoints> axes{};
  Nanoseconds period = 1'000'000;            // control period = SYNC period, ns
  std::uint16_t heartbeat_producer_ms = 10;  // written to 0x1017 of every drive
  Nanoseconds heartbeat_timeout = 50'000'000;
  Nanoseconds sdo_timeout = 50'000'000;
  Nanoseconds boot_timeout = 2'000'000'000;  // NMT reset to all boot-ups, and each start-up phase
  int stale_limit_cycles = 3;        // TPDOs missing this many cycles in a row trips
  int missed_sync_limit = 3;         // late cycles (> 1.5 periods apart) or failed SYNC sends in a row
  int quick_stop_cycles = 50;        // quick stop duration before disable voltage
  int unknown_flood_limit = 64;      // unknown-COB-ID frames in one cycle that trip
  std::size_t receive_budget = 256;  // frames processed per cycle; more = overload
  bool fd = false;                   // CAN FD PDO layout (one TPDO per axis)
  ControlMode initial_mode = ControlMode::position;
  bool backend_adds_gravity = false;
};

enum class MasterPhase : std::uint8_t { idle = 0, booting, configuring, starting, operational, failed };
[[nodiscard]] constexpr const char* to_string(MasterPhase p) noexcept {
  switch (p) {
    case MasterPhase::idle: return "idle";
    case MasterPhase::booting: return "booting";
    case MasterPhase::configuring: return "configuring";
    case MasterPhase::starting: return "starting";
    case MasterPhase::operational: return "operational";
    case MasterPhase::failed: return "failed";
  }
  return "unknown";
}

enum class TripReason : std::uint8_t {
  none = 0,
  drive_fault,      // statusword fault / fault reaction active
  emcy,             // EMCY with a non-zero error code
  heartbeat_lost,   // no heartbeat within heartbeat_timeout
  unexpected_boot,  // a drive rebooted (boot-up heartbeat) or left operational
  bus_off,
  error_passive,
  controller_overflow,  // CAN controller or socket queue overflow
  wrong_length,     // PDO from a configured node with a length that does not match the mapping
  unknown_flood,    // more than unknown_flood_limit unknown frames in one cycle
  receive_overload, // more frames than receive_budget in one cycle
  stale,            // TPDOs missing for stale_limit_cycles
  missed_sync,      // SYNC windows missed (late cycles or failed SYNC sends)
  send_failed,      // RPDO sends failing
  startup_failed,   // boot-up, SDO configuration or NMT start did not complete
  foreign_master,   // an NMT, SYNC, RPDO or SDO request on the bus: only another master sends these
};
[[nodiscard]] constexpr const char* to_string(TripReason r) noexcept {
  switch (r) {
    case TripReason::none: return "none";
    case TripReason::drive_fault: return "drive_fault";
    case TripReason::emcy: return "emcy";
    case TripReason::heartbeat_lost: return "heartbeat_lost";
    case TripReason::unexpected_boot: return "unexpected_boot";
    case TripReason::bus_off: return "bus_off";
    case TripReason::error_passive: return "error_passive";
    case TripReason::controller_overflow: return "controller_overflow";
    case TripReason::wrong_length: return "wrong_length";
    case TripReason::unknown_flood: return "unknown_flood";
    case TripReason::receive_overload: return "receive_overload";
    case TripReason::stale: return "stale";
    case TripReason::missed_sync: return "missed_sync";
    case TripReason::send_failed: return "send_failed";
    case TripReason::startup_failed: return "startup_failed";
    case TripReason::foreign_master: return "foreign_master";
  }
  return "unknown";
}

struct MasterCounters {
  std::uint64_t cycles = 0;
  std::uint64_t frames_received = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t unknown_frames = 0;
  std::uint64_t unexpected_frames = 0;  // NMT/SYNC/RPDO from another master, SDO not awaited
  std::uint64_t malformed_frames = 0;   // wrong length or undecodable from configured nodes
  std::uint64_t error_frames = 0;
  std::uint64_t emcy_frames = 0;
  std::uint64_t missed_syncs = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t limited_commands = 0;   // commands changed by the limiter
  std::uint64_t rejected_commands = 0;  // write() calls refused
  std::uint64_t trips = 0;
};

struct AxisStatus {
  cia402::PowerState power = cia402::PowerState::not_ready_to_switch_on;
  canopen::NmtState nmt = canopen::NmtState::boot_up;
  std::uint16_t statusword = 0;
  std::int8_t mode_display = 0;
  std::int32_t position_inc = 0;
  std::int32_t velocity_inc_s = 0;
  std::int16_t torque_per_mille = 0;
  std::uint16_t emcy_code = 0;
  std::uint16_t controlword = 0;  // last sent
  Nanoseconds last_heartbeat = 0;
  Nanoseconds last_tpdo = 0;
  bool booted = false;
  bool seen_tpdo = false;
  std::array<char, 33> device_name{};
};

class CanopenMaster final : public Arm {
 public:
  // `bus` must outlive the master. The configuration is validated by start().
  CanopenMaster(CanTransport& bus, const CanopenMasterConfig& config) noexcept;

  // Begins the start-up sequence. invalid_argument on a bad configuration (duplicate/invalid node ids,
  // invalid units or limits, period <= 0).
  Status start(Nanoseconds now) noexcept;
  void cycle_input(Nanoseconds now) noexcept;
  void cycle_output(Nanoseconds now) noexcept;

  // Arm contract.
  [[nodiscard]] ArmInfo info() const noexcept override;
  Status read(JointState& out) noexcept override;
  Status write(const ArmCommand& command) noexcept override;
  Status enable(ControlMode mode) noexcept override;
  Status disable() noexcept override;
  Status quick_stop() noexcept override;
  [[nodiscard]] ArmState state() const noexcept override;

  [[nodiscard]] MasterPhase phase() const noexcept { return phase_; }
  [[nodiscard]] TripReason trip_reason() const noexcept { return trip_; }
  [[nodiscard]] int trip_axis() const noexcept { return trip_axis_; }
  [[nodiscard]] const MasterCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const AxisStatus& axis(int i) const noexcept { return axes_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] const CanErrorInfo& last_bus_error() const noexcept { return bus_error_; }
  // Cycles since the trip (0 before any); the safe state (disable voltage sent) holds once this
  // exceeds quick_stop_cycles.
  [[nodiscard]] int cycles_since_trip() const noexcept { return cycles_since_trip_; }
  [[nodiscard]] bool safe_state_reached() const noexcept;

 private:
  static constexpr std::size_t kMaxSdoSteps = 32;
  struct SdoStep {
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::uint8_t size = 0;  // 0 = upload (device name)
    std::uint32_t value = 0;
    bool add_node = false;  // value + node id (PDO COB-IDs)
  };
  struct AxisRuntime {
    canopen::SdoClient sdo{};
    std::size_t step = 0;
    bool reset_phase = false;
    int missing_cycles = 0;
    bool got_tpdo1 = false, got_tpdo2 = false;
    CommandLimiter limiter{};
    double command = 0.0;  // SI target from the last write
    bool has_command = false;
    bool limiter_started = false;  // the limiter has shaped a command since the axis was last held
  };

  void trip(TripReason r, int axis) noexcept;
  void build_sdo_plan(ControlMode mode) noexcept;
  void handle_frame(const CanFrame& f, Nanoseconds now) noexcept;
  void run_startup(Nanoseconds now) noexcept;
  void check_safety(Nanoseconds now) noexcept;
  void queue(const CanFrame& f) noexcept;
  void flush() noexcept;
  [[nodiscard]] int axis_of_node(std::uint8_t node) const noexcept;
  [[nodiscard]] bool all_axes(cia402::PowerState s) const noexcept;
  [[nodiscard]] const LimiterSettings& limits(int axis) const noexcept;
  void reset_limiters() noexcept;

  CanTransport& bus_;
  CanopenMasterConfig config_;
  std::array<AxisStatus, kArmJoints> axes_{};
  std::array<AxisRuntime, kArmJoints> run_{};
  std::array<SdoStep, kMaxSdoSteps> plan_{};
  std::size_t plan_size_ = 0;
  std::array<CanFrame, 64> tx_{};
  std::size_t tx_count_ = 0;
  std::array<CanFrame, 64> rx_{};
  MasterCounters counters_{};
  CanErrorInfo bus_error_{};
  MasterPhase phase_ = MasterPhase::idle;
  MasterPhase after_config_ = MasterPhase::starting;
  Nanoseconds phase_start_ = 0;
  Nanoseconds last_output_ = 0;
  Nanoseconds last_input_ = 0;
  ControlMode mapped_mode_ = ControlMode::position;
  ControlMode mode_ = ControlMode::position;
  cia402::Target target_ = cia402::Target::disabled;
  bool enable_pending_ = false;   // enable() requested, waiting for remap/startup
  TripReason trip_ = TripReason::none;
  int trip_axis_ = -1;
  int cycles_since_trip_ = 0;
  int late_cycles_ = 0;
  int send_fail_cycles_ = 0;
  bool allow_fault_reset_ = false;  // set by disable(): fault reset edges only on request
  bool safe_disabled_ = false;      // after a trip: quick stop done, disable voltage sent
  canopen::PdoMapping rpdo_map_{}, tpdo1_map_{}, tpdo2_map_{};
};

// Runs a controller task between the master's input and output halves of a cycle, so the same task
// runs over CAN under the real-time loop as on the plant under the lockstep runner.
class CanopenCycleTask final : public PeriodicTask {
 public:
  CanopenCycleTask(CanopenMaster& master, PeriodicTask& inner) noexcept : master_(master), inner_(inner) {}
  TickOutcome tick(Nanoseconds now) noexcept override {
    master_.cycle_input(now);
    const TickOutcome o = inner_.tick(now);
    master_.cycle_output(now);
    return o;
  }
  void on_abort() noexcept override {
    inner_.on_abort();
    (void)master_.quick_stop();
  }

 private:
  CanopenMaster& master_;
  PeriodicTask& inner_;
};

}  // namespace retro::hal
