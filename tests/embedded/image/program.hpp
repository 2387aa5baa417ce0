#pragma once
// The test program: fixed inputs through firmware_core, every result printed bit-exactly (report.hpp).
// The same source runs as the bare-metal image (image_main.cpp, under qemu-system-arm) and on the host
// (tests/embedded/host_main.cpp); the ctest test `embedded_qemu_matches_host` compares the two outputs.
//
// Everything lives in static storage or on the stack; nothing allocates (the image has no heap at all).
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "report.hpp"

namespace retro::embedded {

// Section "eigen": a fixed-size Cholesky solve, the dense kernel under every solver in the core.
template <typename S>
void run_eigen_section(Report& r) noexcept {
  Eigen::Matrix<S, 7, 7> b;
  Eigen::Matrix<S, 7, 1> rhs;
  for (int i = 0; i < 7; ++i) {
    rhs(i) = S(0.25) * S(i) - S(0.6);
    for (int j = 0; j < 7; ++j) b(i, j) = S(0.1) * S(i + 1) - S(0.05) * S(j * j) + S(0.3) * S((i * j) % 3);
  }
  const Eigen::Matrix<S, 7, 7> a = b.transpose() * b + S(7) * Eigen::Matrix<S, 7, 7>::Identity();
  const Eigen::Matrix<S, 7, 1> x = a.llt().solve(rhs);
  r.matrix("eigen.llt_solve", x);
}

// Section "libm": the C library functions the core uses. glibc and newlib are different
// implementations; both are within 1 ulp, not necessarily the same ulp (see docs/embedded.md).
template <typename S>
void run_libm_section(Report& r) noexcept {
  using std::atan2, std::cos, std::exp, std::log, std::sin, std::sqrt;
  r.value("libm.sqrt", 0, sqrt(S(2)));
  r.value("libm.sin", 0, sin(S(0.7)));
  r.value("libm.cos", 0, cos(S(1.3)));
  r.value("libm.exp", 0, exp(S(-0.4)));
  r.value("libm.log", 0, log(S(2.5)));
  r.value("libm.atan2", 0, atan2(S(0.3), S(-0.8)));
}

// Runs every section; returns 0 (a failing firmware status is printed and compared, not fatal here).
template <typename S>
int run_program(Report& r) noexcept {
  run_eigen_section<S>(r);
  run_libm_section<S>(r);
  r.integer("end.lines", r.lines() + 1);
  return 0;
}

}  // namespace retro::embedded
