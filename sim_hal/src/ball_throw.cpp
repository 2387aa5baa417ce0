#include "retro/sim/ball_throw.hpp"

#include <cmath>

#include "retro/sim/sim_random.hpp"

namespace retro::sim {

namespace {
bool ordered(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return lo.allFinite() && hi.allFinite() && (lo.array() <= hi.array()).all();
}
Eigen::Vector3d accel(const BallConfig& b, double k, const Eigen::Vector3d& v) {
  return b.gravity_mps2 - k * v.norm() * v;
}
}  // namespace

std::string validate_distribution(const ThrowDistribution& d) {
  if (!ordered(d.release_min_m, d.release_max_m)) return "release_min_m/release_max_m: need finite min <= max";
  if (!ordered(d.target_min_m, d.target_max_m)) return "target_min_m/target_max_m: need finite min <= max";
  if (!std::isfinite(d.flight_time_min_s) || !std::isfinite(d.flight_time_max_s) || d.flight_time_min_s <= 0.0 ||
      d.flight_time_min_s > d.flight_time_max_s)
    return "flight_time_min_s/flight_time_max_s: need 0 < min <= max";
  if (!std::isfinite(d.release_time_s) || d.release_time_s < 0.0) return "release_time_s must be >= 0";
  return {};
}

Eigen::Vector3d ballistic_position(const BallConfig& ball, const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                                   double t_s, double dt_s) {
  const double k = ball.drag_constant_per_m();
  Eigen::Vector3d p = p0, v = v0;
  const long n = std::max(1L, static_cast<long>(std::ceil(t_s / dt_s)));
  const double h = t_s / static_cast<double>(n);
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d k1v = accel(ball, k, v), k1p = v;
    const Eigen::Vector3d v2 = v + 0.5 * h * k1v;
    const Eigen::Vector3d k2v = accel(ball, k, v2), k2p = v2;
    const Eigen::Vector3d v3 = v + 0.5 * h * k2v;
    const Eigen::Vector3d k3v = accel(ball, k, v3), k3p = v3;
    const Eigen::Vector3d v4 = v + h * k3v;
    const Eigen::Vector3d k4v = accel(ball, k, v4), k4p = v4;
    p += h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
    v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
  return p;
}

BallThrow sample_throw(const ThrowDistribution& d, const BallConfig& ball, SimRandom& rng) {
  BallThrow t;
  if (!validate_distribution(d).empty()) return t;
  for (int i = 0; i < 3; ++i) t.position_m(i) = rng.uniform(d.release_min_m(i), d.release_max_m(i));
  for (int i = 0; i < 3; ++i) t.target_m(i) = rng.uniform(d.target_min_m(i), d.target_max_m(i));
  t.flight_time_s = rng.uniform(d.flight_time_min_s, d.flight_time_max_s);
  t.release_time_s = d.release_time_s;
  const double tf = t.flight_time_s;
  // Drag-free: p(T) = p0 + v0 T + g T^2 / 2.
  t.velocity_mps = (t.target_m - t.position_m - 0.5 * tf * tf * ball.gravity_mps2) / tf;
  if (d.compensate_drag && ball.drag_constant_per_m() > 0.0) {
    // Shooting: correct v0 by the miss divided by the flight time (converges for mild drag).
    for (int it = 0; it < 20; ++it) {
      const Eigen::Vector3d miss = t.target_m - ballistic_position(ball, t.position_m, t.velocity_mps, tf, 1e-3);
      t.velocity_mps += miss / tf;
      if (miss.norm() < 1e-9) break;
    }
  }
  return t;
}

BallThrow reference_catch_throw() {
  BallThrow t;
  t.release_time_s = 0.1;
  t.position_m = Eigen::Vector3d(3.0, 0.1, 1.3);
  t.target_m = Eigen::Vector3d(0.5, 0.0, 0.55);
  t.flight_time_s = 0.9;
  const Eigen::Vector3d g(0, 0, -9.81);
  t.velocity_mps = (t.target_m - t.position_m) / t.flight_time_s - 0.5 * g * t.flight_time_s;
  return t;
}

belief::BallParams<double> belief_ball_params(const BallConfig& ball) {
  belief::BallParams<double> b;
  b.mass_kg = ball.mass_kg;
  b.radius_m = ball.radius_m;
  b.drag_coefficient = ball.drag_coefficient;
  b.air_density_kg_m3 = ball.air_density_kgpm3;
  b.gravity_m_s2 = ball.gravity_mps2;
  return b;
}

}  // namespace retro::sim
