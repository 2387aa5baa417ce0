#pragma once
// A Gaussian belief over a 3D point (the ball position at one horizon step): N(mean, covariance).
// The belief trajectory {P(o_0) .. P(o_T)} of the RETRO paper is an array of these.
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

template <typename Scalar>
struct Gaussian3 {
  Vec3<Scalar> mean = Vec3<Scalar>::Zero();              // m, robot base frame
  Mat3<Scalar> covariance = Mat3<Scalar>::Identity();    // m^2, symmetric positive definite
};

}  // namespace retro::belief
