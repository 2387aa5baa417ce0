// Fault injection decorators (see retro/sim/fault_injection.hpp).
#include "retro/sim/fault_injection.hpp"

#include <limits>

namespace retro::sim {

namespace hal = retro::hal;

const char* to_string(FaultKind k) noexcept {
  switch (k) {
    case FaultKind::none: return "none";
    case FaultKind::joint_nan: return "joint_nan";
    case FaultKind::joint_inf: return "joint_inf";
    case FaultKind::joint_frozen: return "joint_frozen";
    case FaultKind::encoder_jump: return "encoder_jump";
    case FaultKind::drive_fault: return "drive_fault";
    case FaultKind::camera_dropout: return "camera_dropout";
    case FaultKind::ball_nan: return "ball_nan";
    case FaultKind::camera_frozen: return "camera_frozen";
    case FaultKind::deadline_overrun: return "deadline_overrun";
    case FaultKind::drive_stuck: return "drive_stuck";
    case FaultKind::drive_lag: return "drive_lag";
    case FaultKind::drive_offset: return "drive_offset";
    case FaultKind::link_force: return "link_force";
    case FaultKind::payload: return "payload";
  }
  return "unknown";
}

namespace {
int clamp_joint(int j) noexcept { return j < 0 ? 0 : (j >= hal::kArmJoints ? hal::kArmJoints - 1 : j); }
}  // namespace

hal::Status FaultyArm::read(hal::JointState& out) noexcept {
  const hal::Status st = inner_.read(out);
  if (st == hal::Status::io_error || st == hal::Status::bus_error) return st;  // `out` untouched: nothing to corrupt
  const auto j = static_cast<std::size_t>(clamp_joint(window_.joint));
  const int ji = static_cast<int>(j);
  const bool in_window = window_.active(out.stamp);  // judged on the true sample time
  switch (window_.kind) {
    case FaultKind::joint_nan:
      if (!in_window) return st;
      ++injections_;
      out.q(ji) = std::numeric_limits<double>::quiet_NaN();
      return st;
    case FaultKind::joint_inf:
      if (!in_window) return st;
      ++injections_;
      out.qd(ji) = std::numeric_limits<double>::infinity();
      return st;
    case FaultKind::joint_frozen:
      if (!in_window) return st;
      ++injections_;
      if (!have_frozen_) {
        frozen_ = out;
        have_frozen_ = true;
      }
      out = frozen_;  // same values, same stamp: what a hung encoder interface delivers
      return st;
    case FaultKind::encoder_jump:
      // persists after its start: the encoder was re-homed wrongly, it does not come back
      if (out.stamp < window_.start) return st;
      ++injections_;
      out.q(ji) += window_.magnitude;
      return st;
    case FaultKind::drive_fault:
      if (in_window) drive_faulted_ = true;  // latched, as a real drive's fault until fault reset
      if (!drive_faulted_) return st;
      ++injections_;
      out.flags[j] |= hal::joint_flag::fault;
      out.error_code[j] = 0x7500;  // CiA 301 EMCY class "communication", as a drive would report
      return hal::Status::fault;
    default:
      return st;
  }
}

hal::Status FaultyArm::write(const hal::ArmCommand& command) noexcept {
  const bool drive_kind = window_.kind == FaultKind::drive_stuck || window_.kind == FaultKind::drive_lag ||
                          window_.kind == FaultKind::drive_offset;
  if (!drive_kind) return inner_.write(command);
  const int j = clamp_joint(window_.joint);
  hal::ArmCommand c = command;
  if (window_.active(command.stamp) && have_last_) {
    ++injections_;
    switch (window_.kind) {
      case FaultKind::drive_stuck:
        stuck_ = true;
        c.value(j) = last_value_;
        break;
      case FaultKind::drive_lag: {
        const double dt = hal::to_seconds(command.stamp - last_stamp_);
        const double a = window_.magnitude > 0.0 && dt > 0.0 ? dt / (window_.magnitude + dt) : 1.0;
        c.value(j) = last_value_ + a * (command.value(j) - last_value_);
        break;
      }
      default: c.value(j) += window_.magnitude; break;
    }
  }
  if (!stuck_ || !window_.active(command.stamp)) last_value_ = c.value(j);
  last_stamp_ = command.stamp;
  have_last_ = true;
  return inner_.write(c);
}

hal::TickOutcome PlantDisturbance::tick(hal::Nanoseconds now) noexcept {
  const bool active = window_.active(now);
  if (active && !applied_) {
    const PlantStatus st = window_.kind == FaultKind::link_force
                               ? plant_.set_external_force(window_.joint, Eigen::Vector3d::Zero(), window_.force_n)
                           : window_.kind == FaultKind::payload ? plant_.set_payload_mass(window_.magnitude)
                                                                : PlantStatus::invalid_argument;
    if (st == PlantStatus::ok) {
      applied_ = true;
      ++injections_;
    }
  } else if (!active && applied_) {
    if (window_.kind == FaultKind::link_force)
      (void)plant_.set_external_force(window_.joint, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    applied_ = false;
  }
  return inner_.tick(now);
}

hal::ArmState FaultyArm::state() const noexcept {
  const hal::ArmState s = inner_.state();
  if (drive_faulted_ && s != hal::ArmState::disabled) return hal::ArmState::fault;
  return s;
}

hal::Status FaultyBallSensor::read(hal::BallObservation* out, std::size_t capacity, std::size_t& count) noexcept {
  const hal::Status st = inner_.read(out, capacity, count);
  const hal::Nanoseconds now = clock_.now();
  switch (window_.kind) {
    case FaultKind::camera_dropout:
      if (window_.active(now) && count > 0) {
        ++injections_;
        swallowed_ += count;
        count = 0;
        return hal::Status::no_data;
      }
      return st;
    case FaultKind::ball_nan:
      for (std::size_t i = 0; i < count; ++i) {
        if (!window_.active(out[i].stamp)) continue;
        ++injections_;
        out[i].position_m.setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      return st;
    case FaultKind::camera_frozen:
      if (!window_.active(now)) return st;
      if (!have_frozen_) {
        if (count == 0) return st;
        frozen_ = out[0];
        have_frozen_ = true;
      }
      if (capacity == 0) return st;
      ++injections_;
      swallowed_ += count;
      out[0] = frozen_;  // the same frame again: same stamp, same sequence number
      count = 1;
      return hal::Status::ok;
    default:
      return st;
  }
}

hal::TickOutcome OverrunTask::tick(hal::Nanoseconds now) noexcept {
  if (window_.kind == FaultKind::deadline_overrun && window_.active(now)) {
    ++injections_;
    return hal::TickOutcome::running;  // the late tick never ran; the arm holds the last command
  }
  return inner_.tick(now);
}

}  // namespace retro::sim
