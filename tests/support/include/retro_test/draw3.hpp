#pragma once
// Three draws of a distribution as a 3-vector, in a fixed order.
//
// Why: in `Eigen::Vector3d(d(rng), d(rng), d(rng))` the order in which the three arguments are evaluated
// is unspecified. GCC evaluates them right to left and clang left to right, so the same seed gave each
// compiler different test cases (the clang sanitizer build drew a mixture pair the GCC build never
// saw). draw3 draws z, then y, then x: GCC's order, so every case the tests were written against under
// GCC is unchanged, and every compiler now draws the same ones.
#include <Eigen/Core>

namespace retro::test {

template <typename Distribution, typename Engine>
Eigen::Vector3d draw3(Distribution& d, Engine& rng) {
  const double z = d(rng);
  const double y = d(rng);
  const double x = d(rng);
  return {x, y, z};
}

}  // namespace retro::test
