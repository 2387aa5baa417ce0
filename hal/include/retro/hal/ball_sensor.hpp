#pragma once
// The ball-sensor contract: time-stamped 3D ball positions from a camera-like sensor.
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "retro/hal/clock.hpp"
#include "retro/hal/status.hpp"

namespace retro::hal {

struct BallObservation {
  Nanoseconds stamp = 0;  // when the image was exposed, on the HAL clock (not when it arrived)
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // ball centre, robot base frame, m
  std::uint32_t sequence = 0;  // increases by one per camera frame; gaps mean dropped frames
  bool valid = false;          // false: the camera saw no ball in this frame (position meaningless)
};

class BallSensor {
 public:
  virtual ~BallSensor() = default;
  // Copy the observations that arrived since the previous call, oldest first, into out[0..capacity).
  // Returns ok with count > 0, no_data with count == 0, stale when nothing arrived within the
  // configured freshness limit, io_error on an OS failure. When more than `capacity` arrived,
  // the newest `capacity` are returned and the rest are counted in dropped().
  virtual Status read(BallObservation* out, std::size_t capacity, std::size_t& count) noexcept = 0;
  // Observations lost to overflow or rejected by validation since construction.
  [[nodiscard]] virtual std::uint64_t dropped() const noexcept = 0;
};

}  // namespace retro::hal
