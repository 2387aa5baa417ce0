#pragma once
// The arm contract: read joint state, write one command, manage the power state.
//
// Units (SI throughout): q in rad, qd in rad/s, tau in N m, time in ns (retro::hal::Nanoseconds).
//
// Torque convention: ArmCommand::tau is the TOTAL joint torque the joint must produce, gravity and
// friction compensation included (the rigid-body convention tau = M qdd + C qd + g + tau_friction).
// A backend whose hardware already compensates gravity (the Franka FCI does) subtracts its own model's
// gravity before sending and says so in ArmInfo::backend_adds_gravity. JointState::tau is the measured
// total joint torque in the same convention.
#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "retro/hal/clock.hpp"
#include "retro/hal/status.hpp"

namespace retro::hal {

inline constexpr int kArmJoints = 7;
using JointVector = Eigen::Matrix<double, kArmJoints, 1>;

enum class ControlMode : std::uint8_t {
  position = 0,  // q target (rad); the drive closes its own position loop (CiA 402 mode 8, CSP)
  velocity = 1,  // qd target (rad/s) (CiA 402 mode 9, CSV)
  torque = 2,    // tau target (N m), total joint torque (CiA 402 mode 10, CST)
};

[[nodiscard]] constexpr const char* to_string(ControlMode m) noexcept {
  switch (m) {
    case ControlMode::position: return "position";
    case ControlMode::velocity: return "velocity";
    case ControlMode::torque: return "torque";
  }
  return "unknown";
}

// Power state of the whole arm (the conjunction of its axes).
enum class ArmState : std::uint8_t {
  disabled = 0,      // no torque; brakes as the hardware has them
  enabling,          // power state machine in progress
  enabled,           // accepting commands in the enabled mode
  quick_stopping,    // decelerating to standstill under the drive's quick-stop ramp
  quick_stopped,     // standing still, holding; needs disable() then enable() to resume
  fault,             // at least one axis faulted; needs disable() (fault reset) then enable()
};

[[nodiscard]] constexpr const char* to_string(ArmState s) noexcept {
  switch (s) {
    case ArmState::disabled: return "disabled";
    case ArmState::enabling: return "enabling";
    case ArmState::enabled: return "enabled";
    case ArmState::quick_stopping: return "quick_stopping";
    case ArmState::quick_stopped: return "quick_stopped";
    case ArmState::fault: return "fault";
  }
  return "unknown";
}

// Per-joint status bits (JointState::flags[i]).
namespace joint_flag {
inline constexpr std::uint16_t enabled = 1u << 0;         // axis in operation enabled
inline constexpr std::uint16_t fault = 1u << 1;           // axis reports a fault
inline constexpr std::uint16_t position_limit = 1u << 2;  // at or beyond a position limit
inline constexpr std::uint16_t stale = 1u << 3;           // this joint's data was not refreshed this cycle
inline constexpr std::uint16_t warning = 1u << 4;         // drive warning bit (not a fault)
inline constexpr std::uint16_t target_reached = 1u << 5;  // CiA 402 statusword bit 10
}  // namespace joint_flag

struct JointState {
  Nanoseconds stamp = 0;              // when this state was sampled
  JointVector q = JointVector::Zero();    // rad
  JointVector qd = JointVector::Zero();   // rad/s
  JointVector tau = JointVector::Zero();  // N m, measured total joint torque
  std::array<std::uint16_t, kArmJoints> flags{};  // joint_flag bits
  std::array<std::uint16_t, kArmJoints> error_code{};  // last fault code per axis (CiA 301 EMCY code), 0 = none
};

struct ArmCommand {
  ControlMode mode = ControlMode::torque;
  JointVector value = JointVector::Zero();  // rad, rad/s or N m according to mode
  Nanoseconds stamp = 0;                    // the tick this command belongs to
};

struct ArmInfo {
  ControlMode supported_modes[3] = {ControlMode::position, ControlMode::velocity, ControlMode::torque};
  int supported_mode_count = 3;
  bool backend_adds_gravity = false;  // see the torque convention above
  bool measures_torque = true;        // JointState::tau is a measurement (false: it stays zero)
  Nanoseconds control_period = 1'000'000;  // the period at which write() is expected, ns
};

class Arm {
 public:
  virtual ~Arm() = default;
  [[nodiscard]] virtual ArmInfo info() const noexcept = 0;
  // Latest joint state. ok, stale (older than one control period: `out` holds it anyway, flagged),
  // fault (state readable, an axis faulted), io_error/bus_error (out unchanged).
  virtual Status read(JointState& out) noexcept = 0;
  // Send one command. invalid_argument on a NaN/inf value or a mode other than the enabled one (the
  // command is dropped and the previous one held); not_ready unless the arm is enabled.
  virtual Status write(const ArmCommand& command) noexcept = 0;
  // Start the power state machine towards enabled in `mode`. Returns ok once requested; poll state().
  virtual Status enable(ControlMode mode) noexcept = 0;
  // Remove torque (and reset a fault). Always accepted.
  virtual Status disable() noexcept = 0;
  // Decelerate to standstill and hold. Always accepted; idempotent.
  virtual Status quick_stop() noexcept = 0;
  [[nodiscard]] virtual ArmState state() const noexcept = 0;
};

}  // namespace retro::hal
