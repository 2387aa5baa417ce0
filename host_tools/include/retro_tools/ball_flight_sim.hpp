#pragma once
// Reference ball-flight simulator for offline tools and tests (host only: heap and <random> are fine).
//
// Independent of firmware_core's fixed-step RK4: an adaptive Dormand-Prince 5(4) integrator (error
// per step below 1e-10 m, m/s) of p' = v, v' = g - k |v| v, with dense output by re-integration to each
// requested time. Throws are generated from a seeded std::mt19937_64, so every library is reproducible.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace retro::tools {

struct FlightParams {
  double drag_k = 0.0;                                // 1/m, rho Cd pi r^2 / (2 m)
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};           // m/s^2
};

using FlightState = Eigen::Matrix<double, 6, 1>;     // (p, v)

inline FlightState flight_derivative(const FlightParams& f, const FlightState& x) {
  FlightState dx;
  const Eigen::Vector3d v = x.tail<3>();
  dx.head<3>() = v;
  dx.tail<3>() = f.gravity - f.drag_k * v.norm() * v;
  return dx;
}

// Integrate from x at time 0 to time t (t >= 0) adaptively (Dormand-Prince 5(4), tolerance tol).
inline FlightState integrate_flight(const FlightParams& f, FlightState x, double t, double tol = 1e-11) {
  double s = 0.0;
  double h = std::min(1e-3, std::max(t, 1e-9));
  int guard = 0;
  while (s < t && guard++ < 1000000) {
    if (s + h > t) h = t - s;
    const FlightState k1 = flight_derivative(f, x);
    const FlightState k2 = flight_derivative(f, x + h * (1.0 / 5) * k1);
    const FlightState k3 = flight_derivative(f, x + h * (3.0 / 40 * k1 + 9.0 / 40 * k2));
    const FlightState k4 = flight_derivative(f, x + h * (44.0 / 45 * k1 - 56.0 / 15 * k2 + 32.0 / 9 * k3));
    const FlightState k5 = flight_derivative(
        f, x + h * (19372.0 / 6561 * k1 - 25360.0 / 2187 * k2 + 64448.0 / 6561 * k3 - 212.0 / 729 * k4));
    const FlightState k6 = flight_derivative(f, x + h * (9017.0 / 3168 * k1 - 355.0 / 33 * k2 + 46732.0 / 5247 * k3 +
                                                         49.0 / 176 * k4 - 5103.0 / 18656 * k5));
    const FlightState x5 =
        x + h * (35.0 / 384 * k1 + 500.0 / 1113 * k3 + 125.0 / 192 * k4 - 2187.0 / 6784 * k5 + 11.0 / 84 * k6);
    const FlightState k7 = flight_derivative(f, x5);
    const FlightState x4 = x + h * (5179.0 / 57600 * k1 + 7571.0 / 16695 * k3 + 393.0 / 640 * k4 -
                                    92097.0 / 339200 * k5 + 187.0 / 2100 * k6 + 1.0 / 40 * k7);
    const double err = (x5 - x4).cwiseAbs().maxCoeff();
    if (err <= tol || h < 1e-9) {
      s += h;
      x = x5;
    }
    const double factor = err > 0 ? 0.9 * std::pow(tol / err, 0.2) : 4.0;
    h = h * std::clamp(factor, 0.2, 4.0);
  }
  return x;
}

// Time (s after the state's time) at which n . p crosses offset going in the direction of motion
// (first crossing with n . v of the given sign: sign > 0 increasing, < 0 decreasing), by scanning in
// steps of 2 ms and bisection to 1e-12 s. Returns false when not crossed within t_max.
inline bool flight_crossing(const FlightParams& f, const FlightState& x0, const Eigen::Vector3d& n, double offset,
                            int sign, double t_max, double& t_cross, FlightState& x_cross) {
  const double step = 0.002;
  FlightState x = x0;
  double t = 0.0;
  double s_prev = n.dot(x.head<3>()) - offset;
  while (t < t_max) {
    const FlightState xn = integrate_flight(f, x, step);
    const double s = n.dot(xn.head<3>()) - offset;
    const bool crossed = sign < 0 ? (s_prev > 0 && s <= 0) : (sign > 0 ? (s_prev < 0 && s >= 0) : (s_prev * s <= 0 && s_prev != 0));
    if (crossed) {
      double a = 0.0, b = step;
      for (int i = 0; i < 60; ++i) {
        const double c = 0.5 * (a + b);
        const double sc = n.dot(integrate_flight(f, x, c).head<3>()) - offset;
        if ((sc > 0) == (s_prev > 0)) a = c;
        else b = c;
      }
      t_cross = t + 0.5 * (a + b);
      x_cross = integrate_flight(f, x, 0.5 * (a + b));
      return true;
    }
    x = xn;
    s_prev = s;
    t += step;
  }
  return false;
}

// A throw towards the robot: release in a box in front of the robot, aimed (ignoring drag) at a point
// of the plane x = aim_x within a box, with a flight time in [t_min, t_max].
struct ThrowSpec {
  Eigen::Vector3d release_min{2.6, -0.6, 1.0}, release_max{3.4, 0.6, 1.6};   // m
  Eigen::Vector3d aim_min{0.45, -0.45, 0.35}, aim_max{0.45, 0.45, 1.05};     // m
  double flight_time_min_s = 0.55, flight_time_max_s = 0.85;
};

struct Throw {
  FlightState x0;  // at release (t = 0)
};

inline Throw sample_throw(const ThrowSpec& spec, const FlightParams& f, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Vector3d p0, aim;
  for (int i = 0; i < 3; ++i) {
    p0(i) = spec.release_min(i) + u(rng) * (spec.release_max(i) - spec.release_min(i));
    aim(i) = spec.aim_min(i) + u(rng) * (spec.aim_max(i) - spec.aim_min(i));
  }
  const double T = spec.flight_time_min_s + u(rng) * (spec.flight_time_max_s - spec.flight_time_min_s);
  Throw th;
  th.x0.head<3>() = p0;
  th.x0.tail<3>() = (aim - p0 - 0.5 * f.gravity * T * T) / T;
  return th;
}

// A camera: rate, Gaussian noise, dropouts and outliers (all from the given generator).
struct CameraSpec {
  double rate_hz = 100.0;
  double noise_sigma_m = 0.003;
  double dropout_probability = 0.0;
  double outlier_probability = 0.0;
  double outlier_min_m = 0.15, outlier_max_m = 0.6;  // outlier displacement range
  double start_s = 0.0;                               // first frame after release
};

struct CameraFrame {
  double t_s;
  Eigen::Vector3d position_m;
  Eigen::Vector3d true_position_m;
  FlightState true_state;
  bool valid;
  bool outlier;
};

// Frames from t = start to t_end (after release).
inline std::vector<CameraFrame> observe_flight(const FlightParams& f, const Throw& th, const CameraSpec& cam, double t_end,
                                               std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  // Drawn z, y, x in separate statements: in Vector3d(n01(rng), n01(rng), n01(rng)) the argument order
  // is unspecified (GCC right to left, clang left to right), so each compiler drew other noise from the
  // same seed. This is GCC's order, so both compilers draw what the GCC build draws.
  const auto normal3 = [&]() {
    const double nz = n01(rng);
    const double ny = n01(rng);
    const double nx = n01(rng);
    return Eigen::Vector3d(nx, ny, nz);
  };
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<CameraFrame> out;
  const double dt = 1.0 / cam.rate_hz;
  FlightState x = th.x0;
  double t_state = 0.0;
  for (int i = 0;; ++i) {
    const double t = cam.start_s + i * dt;
    if (t > t_end) break;
    x = integrate_flight(f, x, t - t_state);
    t_state = t;
    CameraFrame fr;
    fr.t_s = t;
    fr.true_state = x;
    fr.true_position_m = x.head<3>();
    fr.position_m = x.head<3>() + cam.noise_sigma_m * normal3();
    fr.valid = u(rng) >= cam.dropout_probability;
    fr.outlier = u(rng) < cam.outlier_probability;
    if (fr.outlier) {
      Eigen::Vector3d dir = normal3();
      dir.normalize();
      fr.position_m += (cam.outlier_min_m + u(rng) * (cam.outlier_max_m - cam.outlier_min_m)) * dir;
    }
    out.push_back(fr);
  }
  return out;
}

}  // namespace retro::tools
