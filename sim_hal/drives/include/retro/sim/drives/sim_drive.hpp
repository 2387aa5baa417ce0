#pragma once
// Simulated CiA 402 drives: a CANopen slave per axis that answers NMT, SDO (expedited and segmented),
// SYNC and PDOs like a real drive, with heartbeat producer, EMCY on faults, the drive-side power state
// machine and the modes CSP (8), CSV (9) and CST (10).
//
// The joint behind each drive is a JointPlant: by default independent rigid joints (inertia, viscous
// friction); a coupled plant (the CVODE arm, retro::sim) can be plugged in through the same interface.
// Drive-side safety: with no SYNC for sync_timeout while operation enabled the drive goes to quick stop
// active by itself (CiA 402 "abort connection" reaction), decelerating at quick_stop_decel.
#include <array>
#include <cstddef>
#include <cstdint>

#include "retro/hal/arm.hpp"
#include "retro/hal/linux/axis_units.hpp"
#include "retro/hal/linux/can_transport.hpp"
#include "retro/hal/linux/canopen.hpp"
#include "retro/hal/linux/cia402.hpp"
#include "retro/hal/linux/sdo_transfer.hpp"

namespace retro::sim {

// What each drive asks of its joint for one SYNC interval, in SI joint units.
struct JointDemand {
  hal::cia402::OperationMode mode = hal::cia402::OperationMode::none;
  bool powered = false;      // operation enabled (or quick stop active: then mode is velocity with target 0)
  bool quick_stop = false;
  double target = 0.0;       // rad, rad/s or N m
};
struct JointMeasurement {
  double q = 0.0, qd = 0.0, tau = 0.0;  // rad, rad/s, N m
};

class JointPlant {
 public:
  virtual ~JointPlant() = default;
  // Advance all joints by dt_s under the demands; fill the measurements.
  virtual void step(const std::array<JointDemand, hal::kArmJoints>& demand, double dt_s,
                    std::array<JointMeasurement, hal::kArmJoints>& out) noexcept = 0;
  // False after a failure (e.g. the integrator gave up): every drive then faults with EMCY 0x6000.
  [[nodiscard]] virtual bool healthy() const noexcept { return true; }
};

// Independent joints: CSP tracks the target ideally (velocity and torque follow from the motion),
// CSV sets the velocity, CST integrates J qdd = tau - b qd (semi-implicit Euler). Unpowered joints are
// held by their brakes. Quick stop decelerates at quick_stop_decel to standstill.
class IndependentJoints final : public JointPlant {
 public:
  std::array<double, hal::kArmJoints> inertia{0.3, 0.3, 0.2, 0.2, 0.05, 0.05, 0.02};  // kg m^2
  std::array<double, hal::kArmJoints> damping{1.0, 1.0, 0.8, 0.8, 0.3, 0.3, 0.1};     // N m s / rad
  double quick_stop_decel = 20.0;                                                       // rad/s^2
  std::array<JointMeasurement, hal::kArmJoints> state{};
  void step(const std::array<JointDemand, hal::kArmJoints>& demand, double dt_s,
            std::array<JointMeasurement, hal::kArmJoints>& out) noexcept override;
};

struct SimDriveConfig {
  std::uint8_t node = 1;
  hal::AxisUnits units{};
  hal::Nanoseconds sync_timeout = 20'000'000;  // drive-side SYNC watchdog while operation enabled
};

class SimDrive final : public hal::canopen::ObjectDictionary {
 public:
  SimDrive() noexcept : SimDrive(SimDriveConfig{}) {}
  explicit SimDrive(const SimDriveConfig& c) noexcept;
  void configure(const SimDriveConfig& c) noexcept;

  // Power-on / NMT reset: boot-up heartbeat, back to pre-operational with the default (disabled) PDOs.
  void boot(hal::Nanoseconds now, hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept;
  // Handles one frame; appends answers to out (count updated, never beyond capacity).
  // A SYNC returns true: the caller advances the plant and then calls after_sync().
  bool on_frame(const hal::CanFrame& f, hal::Nanoseconds now, hal::CanFrame* out, std::size_t capacity,
                std::size_t& count) noexcept;
  // The demand for the plant for the interval that starts at this SYNC.
  [[nodiscard]] JointDemand demand() const noexcept;
  // After the plant step: store the measurement, send TPDOs.
  void after_sync(const JointMeasurement& m, hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept;
  // Heartbeat producer and the SYNC watchdog.
  void poll(hal::Nanoseconds now, hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept;

  // Fault injection.
  void inject_fault(std::uint16_t emcy_code, hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept;
  void clear_fault() noexcept { fault_present_ = false; }
  void set_heartbeat_enabled(bool on) noexcept { heartbeat_on_ = on; }
  void set_silent(bool on) noexcept { silent_ = on; }           // answers nothing at all
  void set_tpdo_length_error(bool on) noexcept { bad_length_ = on; }  // TPDO1 one byte short

  [[nodiscard]] hal::cia402::PowerState power() const noexcept { return power_; }
  [[nodiscard]] hal::canopen::NmtState nmt() const noexcept { return nmt_; }
  [[nodiscard]] std::uint8_t node() const noexcept { return cfg_.node; }
  [[nodiscard]] std::int8_t mode() const noexcept { return mode_; }
  [[nodiscard]] std::uint16_t controlword() const noexcept { return controlword_; }
  [[nodiscard]] std::int32_t target_position() const noexcept { return target_position_; }
  [[nodiscard]] std::int16_t target_torque() const noexcept { return target_torque_; }
  [[nodiscard]] const JointMeasurement& measurement() const noexcept { return meas_; }
  [[nodiscard]] std::uint64_t syncs() const noexcept { return syncs_; }

  // ObjectDictionary
  std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                     std::size_t& size) noexcept override;
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* in, std::size_t size) noexcept override;

 private:
  struct Pdo {
    std::uint32_t cob_id = 0x80000000u;
    std::uint8_t transmission = 1;
    hal::canopen::PdoMapping map{};
  };
  struct Entry {
    void* ptr = nullptr;
    std::uint8_t size = 0;
    bool writable = false;
    bool rx_mappable = false;
    bool tx_mappable = false;
    bool is_signed = false;
  };
  Entry find(std::uint16_t index, std::uint8_t sub) noexcept;
  void reset_communication() noexcept;
  void apply_rpdo(const Pdo& p, const hal::CanFrame& f) noexcept;
  void push(const hal::CanFrame& f, hal::CanFrame* out, std::size_t capacity, std::size_t& count) noexcept;

  SimDriveConfig cfg_{};
  hal::canopen::SdoServer sdo_{};
  hal::canopen::NmtState nmt_ = hal::canopen::NmtState::boot_up;
  hal::cia402::PowerState power_ = hal::cia402::PowerState::not_ready_to_switch_on;
  std::array<Pdo, 4> rpdo_{}, tpdo_{};
  std::array<char, 24> name_{};
  std::uint32_t device_type_ = 0x00020192u;  // CiA 402 servo drive
  std::uint8_t error_register_ = 0;
  std::uint16_t heartbeat_ms_ = 0;
  std::uint16_t controlword_ = 0, previous_controlword_ = 0, statusword_ = 0x0040;
  std::uint16_t error_code_ = 0;
  std::int8_t mode_ = 0, mode_display_ = 0;
  std::int32_t position_ = 0, velocity_ = 0, target_position_ = 0, target_velocity_ = 0;
  std::int16_t torque_ = 0, target_torque_ = 0;
  std::uint32_t rated_torque_mNm_ = 870;
  std::uint32_t supported_modes_ = (1u << 7) | (1u << 8) | (1u << 9);
  JointMeasurement meas_{};
  hal::Nanoseconds last_heartbeat_ = 0, last_sync_ = 0;
  std::uint64_t syncs_ = 0;
  bool fault_present_ = false;
  bool heartbeat_on_ = true;
  bool silent_ = false;
  bool bad_length_ = false;
  bool watchdog_stop_ = false;
};

// Seven drives on one transport, polled by the caller (single thread) or by a thread of its own.
class SimDriveSet {
 public:
  SimDriveSet(hal::CanTransport& bus, const std::array<SimDriveConfig, hal::kArmJoints>& configs,
              JointPlant* plant = nullptr) noexcept;
  // Power on every drive (boot-up heartbeats).
  void boot(hal::Nanoseconds now) noexcept;
  // Receive everything pending, answer, run SYNCs through the plant, heartbeats. Returns frames handled.
  std::size_t poll(hal::Nanoseconds now) noexcept;
  SimDrive& drive(int i) noexcept { return drives_[static_cast<std::size_t>(i)]; }
  IndependentJoints& default_plant() noexcept { return joints_; }
  // Send frames directly (fault injection output).
  void send_pending() noexcept;
  hal::CanFrame* scratch() noexcept { return tx_.data(); }

 private:
  hal::CanTransport& bus_;
  std::array<SimDrive, hal::kArmJoints> drives_;
  IndependentJoints joints_{};
  JointPlant* plant_ = nullptr;
  std::array<hal::CanFrame, 256> tx_{};
  std::size_t tx_count_ = 0;
  std::array<hal::CanFrame, 128> rx_{};
  hal::Nanoseconds last_sync_ = 0;
  std::array<JointMeasurement, hal::kArmJoints> meas_{};
  bool plant_failed_ = false;

 public:
  // Fault injection helpers that transmit immediately.
  void inject_fault(int axis, std::uint16_t code) noexcept;
};

}  // namespace retro::sim
