#pragma once
// One camera-like observation of the ball: a time stamp, a 3D position and a validity flag.
//
// Conversion from the HAL (retro::hal::BallObservation): t_s = hal::to_seconds(stamp) (the exposure
// time, not the arrival time), position_m = position_m.cast<Scalar>(), valid = valid. With Scalar = float,
// express t_s relative to a recent epoch (for example the start of the throw): float seconds since boot
// lose milliseconds after a few hours.
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

template <typename Scalar>
struct Observation {
  Scalar t_s = Scalar(0);                             // s, exposure time on the controller clock
  Vec3<Scalar> position_m = Vec3<Scalar>::Zero();     // m, ball centre in the robot base frame
  bool valid = false;                                 // false: no ball in this frame (position ignored)
};

}  // namespace retro::belief
