#include "retro/sim/sim_arm.hpp"

#include <cmath>
#include <numbers>

namespace retro::sim {

using retro::hal::ArmState;
using retro::hal::ControlMode;
using retro::hal::Status;
namespace jf = retro::hal::joint_flag;

std::string validate_config(const JointSensorConfig& c) {
  if (!std::isfinite(c.encoder_counts_per_rev) || c.encoder_counts_per_rev < 1.0)
    return "joints.encoder_counts_per_rev must be >= 1";
  if (!std::isfinite(c.velocity_noise_std_radps) || c.velocity_noise_std_radps < 0.0)
    return "joints.velocity_noise_std_radps must be >= 0";
  if (!std::isfinite(c.torque_noise_std_nm) || c.torque_noise_std_nm < 0.0)
    return "joints.torque_noise_std_nm must be >= 0";
  if (c.enable_delay_ticks < 0) return "joints.enable_delay_ticks must be >= 0";
  if (!std::isfinite(c.standstill_speed_radps) || c.standstill_speed_radps <= 0.0)
    return "joints.standstill_speed_radps must be > 0";
  return {};
}

namespace {
DriveMode drive_mode_of(ControlMode m) {
  switch (m) {
    case ControlMode::position: return DriveMode::position;
    case ControlMode::velocity: return DriveMode::velocity;
    case ControlMode::torque: return DriveMode::torque;
  }
  return DriveMode::braked;
}
}  // namespace

SimArm::SimArm(Plant& plant, SimRandom& rng, const JointSensorConfig& config, retro::hal::Nanoseconds control_period)
    : plant_(plant), rng_(rng), config_(config), period_(control_period) {}

retro::hal::ArmInfo SimArm::info() const noexcept {
  retro::hal::ArmInfo i;
  i.backend_adds_gravity = false;
  i.control_period = period_;
  return i;
}

void SimArm::reset() noexcept {
  state_ = ArmState::disabled;
  mode_ = ControlMode::torque;
  enable_countdown_ = 0;
  sampled_ = false;
  error_code_ = 0;
  latest_ = {};
  last_command_ = {};
}

void SimArm::set_fault(std::uint16_t error_code) noexcept {
  state_ = ArmState::fault;
  error_code_ = error_code;
  plant_.set_drive_mode(DriveMode::braked);
}

void SimArm::sample(retro::hal::Nanoseconds now) noexcept {
  // Power state machine first, so that the state read in this tick is the one the task acts on.
  if (state_ == ArmState::enabling) {
    if (enable_countdown_ > 0) --enable_countdown_;
    if (enable_countdown_ == 0) {
      plant_.set_drive_mode(drive_mode_of(mode_));
      state_ = ArmState::enabled;
    }
  }
  const PlantState& s = plant_.state();
  if (state_ == ArmState::quick_stopping && (s.qd.array().abs() < config_.standstill_speed_radps).all()) {
    // Standing still: hold the position in position mode (the drive's own loop).
    plant_.set_drive_mode(DriveMode::position);
    state_ = ArmState::quick_stopped;
  }
  const double res = 2.0 * std::numbers::pi / config_.encoder_counts_per_rev;
  const JointVector qmin = plant_.joint_min(), qmax = plant_.joint_max();
  latest_.stamp = now;
  for (int j = 0; j < 7; ++j) {
    latest_.q(j) = std::round(s.q(j) / res) * res;
    latest_.qd(j) = s.qd(j) + config_.velocity_noise_std_radps * rng_.normal();
  }
  for (int j = 0; j < 7; ++j) latest_.tau(j) = s.tau_act(j) + config_.torque_noise_std_nm * rng_.normal();
  for (int j = 0; j < 7; ++j) {
    const auto ju = static_cast<std::size_t>(j);
    std::uint16_t f = 0;
    if (state_ == ArmState::enabled || state_ == ArmState::quick_stopping || state_ == ArmState::quick_stopped)
      f |= jf::enabled;
    if (state_ == ArmState::fault) f |= jf::fault;
    if (s.q(j) <= qmin(j) || s.q(j) >= qmax(j)) f |= jf::position_limit;
    latest_.flags[ju] = f;
    latest_.error_code[ju] = state_ == ArmState::fault ? error_code_ : 0;
  }
  sampled_ = true;
}

Status SimArm::read(retro::hal::JointState& out) noexcept {
  if (!sampled_) {
    out = latest_;
    for (auto& f : out.flags) f |= jf::stale;
    return Status::stale;
  }
  out = latest_;
  return state_ == ArmState::fault ? Status::fault : Status::ok;
}

Status SimArm::write(const retro::hal::ArmCommand& command) noexcept {
  if (!command.value.allFinite()) return Status::invalid_argument;
  if (state_ != ArmState::enabled) return Status::not_ready;
  if (command.mode != mode_) return Status::invalid_argument;
  if (plant_.set_command(command.value) != PlantStatus::ok) return Status::invalid_argument;
  last_command_ = command;
  return Status::ok;
}

Status SimArm::enable(ControlMode mode) noexcept {
  if (mode != ControlMode::position && mode != ControlMode::velocity && mode != ControlMode::torque)
    return Status::invalid_argument;
  if (state_ == ArmState::fault || state_ == ArmState::quick_stopping || state_ == ArmState::quick_stopped)
    return Status::not_ready;
  if (state_ == ArmState::enabled && mode == mode_) return Status::ok;
  mode_ = mode;
  last_command_ = {};
  last_command_.mode = mode;
  if (state_ == ArmState::enabled) {  // mode switch while enabled
    plant_.set_drive_mode(drive_mode_of(mode));
    return Status::ok;
  }
  state_ = ArmState::enabling;
  enable_countdown_ = config_.enable_delay_ticks;
  if (enable_countdown_ == 0) {
    plant_.set_drive_mode(drive_mode_of(mode_));
    state_ = ArmState::enabled;
  }
  return Status::ok;
}

Status SimArm::disable() noexcept {
  plant_.set_drive_mode(DriveMode::braked);
  state_ = ArmState::disabled;
  error_code_ = 0;
  return Status::ok;
}

Status SimArm::quick_stop() noexcept {
  if (state_ == ArmState::enabled || state_ == ArmState::enabling) {
    plant_.set_drive_mode(DriveMode::quick_stop);
    state_ = ArmState::quick_stopping;
  }
  return Status::ok;
}

ArmState SimArm::state() const noexcept { return state_; }

}  // namespace retro::sim
