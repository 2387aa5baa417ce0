#pragma once
// Per-axis unit conversion between drive units and SI joint units.
//   position: encoder increments (i32, motor side) <-> rad (joint side)
//   velocity: increments/s (i32) <-> rad/s
//   torque:   per mille of the motor's rated torque (i16) <-> N m at the joint (times the gear ratio)
// joint = sign * motor / gear_ratio (+ offset for position); joint torque = sign * motor torque * gear_ratio.
#include <cmath>
#include <cstdint>
#include <limits>

namespace retro::hal {

enum class UnitStatus : std::uint8_t {
  ok = 0,
  not_finite,    // the SI value is NaN or infinite; the output is 0
  out_of_range,  // the SI value does not fit the drive type; the output is saturated
};
[[nodiscard]] constexpr const char* to_string(UnitStatus s) noexcept {
  switch (s) {
    case UnitStatus::ok: return "ok";
    case UnitStatus::not_finite: return "not_finite";
    case UnitStatus::out_of_range: return "out_of_range";
  }
  return "unknown";
}

struct AxisUnits {
  double increments_per_motor_rev = 524288.0;  // 19-bit encoder
  double gear_ratio = 100.0;                   // motor revolutions per joint revolution (> 0)
  double rated_torque_Nm = 0.87;               // motor rated torque (0x6076), N m (> 0)
  double position_offset_rad = 0.0;            // joint angle at zero increments
  int sign = 1;                                // +1 or -1: motor direction relative to the joint

  [[nodiscard]] bool valid() const noexcept {
    return std::isfinite(increments_per_motor_rev) && increments_per_motor_rev > 0 && std::isfinite(gear_ratio) &&
           gear_ratio > 0 && std::isfinite(rated_torque_Nm) && rated_torque_Nm > 0 &&
           std::isfinite(position_offset_rad) && (sign == 1 || sign == -1);
  }
  // rad per increment at the joint: the position quantum.
  [[nodiscard]] double rad_per_increment() const noexcept {
    return 2.0 * 3.14159265358979323846 / (increments_per_motor_rev * gear_ratio);
  }
  // N m per per-mille at the joint: the torque quantum.
  [[nodiscard]] double joint_Nm_per_mille() const noexcept { return rated_torque_Nm * gear_ratio / 1000.0; }

  [[nodiscard]] double position_to_si(std::int32_t inc) const noexcept {
    return sign * static_cast<double>(inc) * rad_per_increment() + position_offset_rad;
  }
  [[nodiscard]] double velocity_to_si(std::int32_t inc_per_s) const noexcept {
    return sign * static_cast<double>(inc_per_s) * rad_per_increment();
  }
  [[nodiscard]] double torque_to_si(std::int16_t per_mille) const noexcept {
    return sign * static_cast<double>(per_mille) * joint_Nm_per_mille();
  }
  UnitStatus position_from_si(double rad, std::int32_t& inc) const noexcept {
    return round_saturate<std::int32_t>((rad - position_offset_rad) / rad_per_increment() * sign, inc);
  }
  UnitStatus velocity_from_si(double rad_s, std::int32_t& inc_per_s) const noexcept {
    return round_saturate<std::int32_t>(rad_s / rad_per_increment() * sign, inc_per_s);
  }
  UnitStatus torque_from_si(double Nm, std::int16_t& per_mille) const noexcept {
    return round_saturate<std::int16_t>(Nm / joint_Nm_per_mille() * sign, per_mille);
  }

 private:
  template <typename I>
  static UnitStatus round_saturate(double x, I& out) noexcept {
    if (!std::isfinite(x)) {
      out = 0;
      return UnitStatus::not_finite;
    }
    const double r = std::nearbyint(x);
    constexpr double lo = static_cast<double>(std::numeric_limits<I>::min());
    constexpr double hi = static_cast<double>(std::numeric_limits<I>::max());
    if (r < lo) {
      out = std::numeric_limits<I>::min();
      return UnitStatus::out_of_range;
    }
    if (r > hi) {
      out = std::numeric_limits<I>::max();
      return UnitStatus::out_of_range;
    }
    out = static_cast<I>(r);
    return UnitStatus::ok;
  }
};

}  // namespace retro::hal
