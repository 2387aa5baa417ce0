#pragma once
// Fixed-size Eigen aliases used throughout firmware_core.
//
// Why: every dimension in the core is known at compile time (7 joints, 14 states, horizon T), so every
// buffer is a fixed-size Eigen object that lives inside a model, data or workspace struct. Nothing here
// allocates. Dimensions are template parameters; code that combines them static_asserts they agree.
#include <Eigen/Core>

namespace retro {

template <typename Scalar, int Rows>
using Vec = Eigen::Matrix<Scalar, Rows, 1>;

template <typename Scalar, int Rows, int Cols>
using Mat = Eigen::Matrix<Scalar, Rows, Cols>;

template <typename Scalar>
using Vec3 = Vec<Scalar, 3>;
template <typename Scalar>
using Mat3 = Mat<Scalar, 3, 3>;

// Eigen's run-time dimension marker must never appear in firmware_core.
template <int N>
inline constexpr bool is_fixed_dimension = (N != Eigen::Dynamic) && (N > 0);

}  // namespace retro
