#pragma once
// Command rate and jerk limits enforced in the HAL, independent of the controller.
//
// Per axis, the commanded value v (rad, rad/s or N m) is shaped so that |v| <= value_max, its first
// difference |dv/dt| <= rate_max, its second |d2v/dt2| <= accel_max and its third |d3v/dt3| <= jerk_max
// (a limit of 0 disables that level). For position commands rate/accel/jerk are joint velocity,
// acceleration and jerk; for torque commands rate is dtau/dt. The acceleration is chosen within the
// jerk bound and early enough that the rate limit is reached with zero acceleration; the value limit
// is hard (it wins over the jerk bound). Every call that changed the command is counted in limited().
// Pure arithmetic, no allocation.
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace retro::hal {

struct LimiterSettings {
  double value_min = -1e300, value_max = 1e300;
  double rate_max = 0.0;   // unit/s
  double accel_max = 0.0;  // unit/s^2
  double jerk_max = 0.0;   // unit/s^3
};

class CommandLimiter {
 public:
  // Starts from a known value at rest (e.g. the measured position, or zero torque).
  void reset(double value) noexcept {
    value_ = std::isfinite(value) ? value : 0.0;
    rate_ = 0.0;
    accel_ = 0.0;
  }
  // One period dt_s > 0. A non-finite `desired` holds the previous value (counted as limited).
  // Returns the shaped command.
  double apply(const LimiterSettings& s, double desired, double dt_s) noexcept {
    if (!(dt_s > 0) || !std::isfinite(desired)) {
      ++limited_;
      rate_ = 0.0;
      accel_ = 0.0;
      return value_;
    }
    bool clamped = false;
    const double rate_wanted = (desired - value_) / dt_s;
    double accel = (rate_wanted - rate_) / dt_s;
    auto clamp_to = [&clamped](double x, double lo, double hi) {
      const double y = std::clamp(x, lo, hi);
      if (y != x) clamped = true;
      return y;
    };
    if (s.jerk_max > 0) {
      const double jdt = s.jerk_max * dt_s;
      accel = clamp_to(accel, accel_ - jdt, accel_ + jdt);
      if (s.rate_max > 0) {
        // Leave room to bring the acceleration back to zero (in steps of jerk_max * dt) before the
        // rate reaches its limit: a = k jdt needs a rate margin of jerk_max dt^2 k (k + 1) / 2.
        const double upper = std::max(max_steps(s.rate_max - rate_, jdt * dt_s) * jdt, accel_ - jdt);
        const double lower = std::min(-max_steps(s.rate_max + rate_, jdt * dt_s) * jdt, accel_ + jdt);
        accel = clamp_to(accel, lower, upper);
      }
    }
    if (s.accel_max > 0) accel = clamp_to(accel, -s.accel_max, s.accel_max);
    double rate = rate_ + accel * dt_s;
    if (s.rate_max > 0) rate = clamp_to(rate, -s.rate_max, s.rate_max);
    const double v = clamp_to(value_ + rate * dt_s, s.value_min, s.value_max);  // hard limit, wins over jerk
    rate = (v - value_) / dt_s;
    accel_ = (rate - rate_) / dt_s;
    rate_ = rate;
    value_ = v;
    if (clamped) ++limited_;
    return v;
  }
  [[nodiscard]] double value() const noexcept { return value_; }
  [[nodiscard]] std::uint64_t limited() const noexcept { return limited_; }

 private:
  // Largest k >= 0 with unit * k (k + 1) / 2 <= margin.
  static double max_steps(double margin, double unit) noexcept {
    if (!(margin > 0) || !(unit > 0)) return 0.0;
    return std::floor((-1.0 + std::sqrt(1.0 + 8.0 * margin / unit)) / 2.0);
  }
  double value_ = 0.0;
  double rate_ = 0.0;
  double accel_ = 0.0;
  std::uint64_t limited_ = 0;
};

}  // namespace retro::hal
