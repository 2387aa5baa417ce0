#pragma once
// A Gaussian belief over a 3D point (the ball position at one horizon step): N(mean, covariance).
// The belief trajectory {P(o_0) .. P(o_T)} of the RETRO paper is an array of these.
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

template <typename Scalar>
struct Gaussian3 {
  Vec3<Scalar> mean = Vec3<Scalar>::Zero();              // m, robot base frame
  Mat3<Scalar> covariance = Mat3<Scalar>::Identity();    // m^2, symmetric positive definite
};

// True when mean and covariance are finite and the covariance is symmetric (to a relative 1e-9 of its
// largest entry) with a non-negative diagonal. A cheap sanity check for values coming from outside;
// positive definiteness itself is checked where a Cholesky factor is taken (kl_divergence.hpp).
template <typename Scalar>
[[nodiscard]] inline bool is_valid(const Gaussian3<Scalar>& g) noexcept {
  if (!all_finite(g.mean) || !all_finite(g.covariance)) return false;
  const Scalar scale = g.covariance.cwiseAbs().maxCoeff();
  for (int i = 0; i < 3; ++i) {
    if (g.covariance(i, i) < Scalar(0)) return false;
    for (int j = i + 1; j < 3; ++j) {
      using std::abs;
      if (abs(g.covariance(i, j) - g.covariance(j, i)) > Scalar(1e-9) * scale) return false;
    }
  }
  return true;
}

}  // namespace retro::belief
