#pragma once
// Intercept choice: where and when the hand meets the ball.
//
// The controller's own choice rule (the belief engineer's plane-crossing predictor answers a different
// question): scan the predicted mean path of the ball from the tracker state in steps of scan_step_s up
// to max_lead_s ahead; among the samples at least min_lead_s ahead that lie in the reachable shell
// (r_min <= |p - shoulder| <= r_max, z >= z_min, x >= x_min) choose the one that minimises
//     |p - p_rest| + speed_weight * |v_ball|   (m, with speed_weight in s)
// i.e. the point nearest to where the hand rests, preferring slow ball segments (the plant rejects a
// catch faster than a relative-speed limit). After the first plan the TIME is kept and only the point at
// that time moves (the RETRO belief is indexed by time), unless it leaves the reachable shell.
// Bounded: at most kMaxInterceptScan RK4 steps.
#include <cmath>
#include <cstdint>

#include "retro/belief/ball_dynamics.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::control {

inline constexpr int kMaxInterceptScan = 1024;

template <typename Scalar>
struct InterceptSettings {
  Vec3<Scalar> shoulder_m = Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(0.333));  // m, joint 2 axis height
  Scalar r_min_m = Scalar(0.30);        // m
  Scalar r_max_m = Scalar(0.78);        // m (the Panda reaches 0.855 m; margin for orientation)
  Scalar z_min_m = Scalar(0.20);        // m, above the table
  Scalar x_min_m = Scalar(0.20);        // m, in front of the base
  Vec3<Scalar> rest_point_m = Vec3<Scalar>(Scalar(0.45), Scalar(0), Scalar(0.55));  // m
  Scalar speed_weight_s = Scalar(0.02); // s: 1 m/s of ball speed costs 2 cm of hand travel
  Scalar min_lead_s = Scalar(0.25);     // s: the arm needs this long at least
  Scalar max_lead_s = Scalar(1.5);      // s
  Scalar scan_step_s = Scalar(0.005);   // s
};

template <typename Scalar>
struct Intercept {
  bool found = false;
  Scalar time_s = Scalar(0);                        // absolute time of the meeting
  Vec3<Scalar> point_m = Vec3<Scalar>::Zero();      // predicted ball position then
  Vec3<Scalar> velocity_m_s = Vec3<Scalar>::Zero(); // predicted ball velocity then
};

template <typename Scalar>
[[nodiscard]] inline bool reachable(const InterceptSettings<Scalar>& s, const Vec3<Scalar>& p) noexcept {
  const Scalar r = (p - s.shoulder_m).norm();
  return r >= s.r_min_m && r <= s.r_max_m && p.z() >= s.z_min_m && p.x() >= s.x_min_m;
}

// Choose the intercept from the ball state (p, v) at time t_ball_s, for a controller at now_s.
// Failure: found == false (no reachable sample in the window, or a non-finite input).
template <typename Scalar>
[[nodiscard]] inline Intercept<Scalar> choose_intercept(const InterceptSettings<Scalar>& s,
                                                        const belief::BallParams<Scalar>& ball,
                                                        const Vec3<Scalar>& p0, const Vec3<Scalar>& v0,
                                                        Scalar t_ball_s, Scalar now_s) noexcept {
  Intercept<Scalar> best;
  if (!all_finite(p0) || !all_finite(v0) || !is_finite(t_ball_s) || !is_finite(now_s) ||
      !(s.scan_step_s > Scalar(0)))
    return best;
  const Scalar k = ball.drag_k();
  Vec3<Scalar> p = p0, v = v0;
  Scalar t = t_ball_s;
  Scalar best_score = Scalar(0);
  for (int i = 0; i < kMaxInterceptScan; ++i) {
    if (t - now_s > s.max_lead_s) break;
    if (t - now_s >= s.min_lead_s && reachable(s, p)) {
      const Scalar score = (p - s.rest_point_m).norm() + s.speed_weight_s * v.norm();
      if (!best.found || score < best_score) {
        best.found = true;
        best_score = score;
        best.time_s = t;
        best.point_m = p;
        best.velocity_m_s = v;
      }
    }
    belief::rk4_step(ball.gravity_m_s2, k, s.scan_step_s, p, v);
    t += s.scan_step_s;
    if (!all_finite(p) || !all_finite(v)) break;
  }
  return best;
}

// The ball's predicted (p, v) at a fixed time t_s (the kept intercept time). Bounded substeps.
template <typename Scalar>
[[nodiscard]] inline Intercept<Scalar> predict_at(const belief::BallParams<Scalar>& ball, const Vec3<Scalar>& p0,
                                                  const Vec3<Scalar>& v0, Scalar t_ball_s, Scalar t_s) noexcept {
  Intercept<Scalar> r;
  if (!all_finite(p0) || !all_finite(v0) || !is_finite(t_ball_s) || !is_finite(t_s)) return r;
  using std::ceil;
  const Scalar dt = t_s - t_ball_s;
  Scalar n_f = ceil((dt < Scalar(0) ? -dt : dt) / Scalar(0.005));
  if (!(n_f >= Scalar(1))) n_f = Scalar(1);
  if (n_f > Scalar(kMaxInterceptScan)) n_f = Scalar(kMaxInterceptScan);
  const int n = static_cast<int>(n_f);
  const Scalar h = dt / n_f;
  Vec3<Scalar> p = p0, v = v0;
  for (int i = 0; i < n; ++i) belief::rk4_step(ball.gravity_m_s2, ball.drag_k(), h, p, v);
  if (!all_finite(p) || !all_finite(v)) return r;
  r.found = true;
  r.time_s = t_s;
  r.point_m = p;
  r.velocity_m_s = v;
  return r;
}

}  // namespace retro::control
