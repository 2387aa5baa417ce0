#pragma once
// The simulated arm (retro::hal::Arm) on top of the Plant: joint encoders, velocity and torque sensors
// with noise from the run's SimRandom, and the power state machine of a CiA 402-like drive set.
//
// Torque convention: as the HAL documents, ArmCommand::tau in torque mode is the total joint torque
// (gravity and friction compensation included); backend_adds_gravity = false. JointState::tau is the
// actuator torque (after saturation and lag) plus sensor noise. In position/velocity mode the simulated
// drive adds the model's gravity torque itself when ActuatorConfig::drive_gravity_feedforward is set.
#include <cstdint>

#include "retro/hal/arm.hpp"
#include "retro/sim/plant.hpp"
#include "retro/sim/sim_random.hpp"

namespace retro::sim {

struct JointSensorConfig {
  double encoder_counts_per_rev = 524288.0;  // 2^19 counts: q is rounded to 2 pi / counts, rad
  double velocity_noise_std_radps = 1e-4;    // Gaussian noise on qd, rad/s
  double torque_noise_std_nm = 0.05;         // Gaussian noise on tau, N m
  int enable_delay_ticks = 1;                // control periods from enable() to enabled
  double standstill_speed_radps = 1e-3;      // quick stop ends when every |qd| is below this, rad/s
  bool fault_on_plant_failure = true;        // a CVODE failure puts the arm in ArmState::fault
};

[[nodiscard]] std::string validate_config(const JointSensorConfig& c);

class SimArm final : public retro::hal::Arm {
 public:
  SimArm(Plant& plant, SimRandom& rng, const JointSensorConfig& config = {},
         retro::hal::Nanoseconds control_period = 1'000'000);

  // hal::Arm
  [[nodiscard]] retro::hal::ArmInfo info() const noexcept override;
  retro::hal::Status read(retro::hal::JointState& out) noexcept override;
  retro::hal::Status write(const retro::hal::ArmCommand& command) noexcept override;
  retro::hal::Status enable(retro::hal::ControlMode mode) noexcept override;
  retro::hal::Status disable() noexcept override;
  retro::hal::Status quick_stop() noexcept override;
  [[nodiscard]] retro::hal::ArmState state() const noexcept override;

  // Runner side: sample the sensors from the plant state at `now` (once per control period; draws 14
  // normals from the RNG in joint order: qd noise then tau noise) and advance the power state machine.
  void sample(retro::hal::Nanoseconds now) noexcept;
  // Back to disabled, no command, nothing sampled.
  void reset() noexcept;
  // Put the arm in fault (the runner calls it on a plant failure).
  void set_fault(std::uint16_t error_code) noexcept;
  [[nodiscard]] const retro::hal::ArmCommand& last_command() const noexcept { return last_command_; }
  [[nodiscard]] retro::hal::ControlMode enabled_mode() const noexcept { return mode_; }
  [[nodiscard]] const JointSensorConfig& config() const noexcept { return config_; }

 private:
  Plant& plant_;
  SimRandom& rng_;
  JointSensorConfig config_;
  retro::hal::Nanoseconds period_;
  retro::hal::ArmState state_ = retro::hal::ArmState::disabled;
  retro::hal::ControlMode mode_ = retro::hal::ControlMode::torque;
  int enable_countdown_ = 0;
  bool sampled_ = false;
  std::uint16_t error_code_ = 0;
  retro::hal::JointState latest_{};
  retro::hal::ArmCommand last_command_{};
};

}  // namespace retro::sim
