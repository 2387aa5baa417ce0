#pragma once
// The belief trajectory {P(o_0) .. P(o_T)} of the RETRO paper: the Gaussian belief of the ball position
// at t0 + k dt, k = 0..T, predicted from the tracker's filtered state through the linearised drag
// dynamics (ball_dynamics.hpp), and the predicted crossing of a plane (for intercept choice).
#include <array>
#include <cmath>
#include <cstdint>

#include "retro/belief/ball_dynamics.hpp"
#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/gaussian3.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

inline constexpr int kMaxHorizonSubsteps = 8;  // mean substeps per horizon step, at most

template <typename Scalar, int T>
struct BeliefTrajectory {
  static_assert(T >= 1 && T <= 100000, "horizon T must be a positive compile-time constant");
  static constexpr int kHorizon = T;
  std::array<Gaussian3<Scalar>, static_cast<std::size_t>(T) + 1> steps{};  // steps[k]: position belief at t0_s + k dt_s
  Scalar t0_s = Scalar(0);                       // s, time of steps[0]
  Scalar dt_s = Scalar(0);                       // s, spacing

  [[nodiscard]] Gaussian3<Scalar>& operator[](int k) noexcept { return steps[static_cast<std::size_t>(k)]; }
  [[nodiscard]] const Gaussian3<Scalar>& operator[](int k) const noexcept {
    return steps[static_cast<std::size_t>(k)];
  }
  [[nodiscard]] Scalar time_at(int k) const noexcept { return t0_s + static_cast<Scalar>(k) * dt_s; }
};

enum class PredictionStatus : std::uint8_t {
  ok = 0,
  no_track,          // tracker is not tracking (no_track / initialising / lost): output untouched
  invalid_argument,  // non-finite t0, dt <= 0 or non-finite, or t0 earlier than the filter time by > 1 s
  numerical,         // the propagated belief became non-finite: output untouched
  not_found,         // (crossing) the plane is not crossed within the search window
};

[[nodiscard]] constexpr const char* to_string(PredictionStatus s) noexcept {
  switch (s) {
    case PredictionStatus::ok: return "ok";
    case PredictionStatus::no_track: return "no_track";
    case PredictionStatus::invalid_argument: return "invalid_argument";
    case PredictionStatus::numerical: return "numerical";
    case PredictionStatus::not_found: return "not_found";
  }
  return "unknown";
}

// Predict the belief trajectory from (x, P) at time t_x to t0_s + k dt_s, k = 0..T.
// The gap t0 - t_x is bridged by the tracker's own propagation (RK4 and propagate_covariance, at most
// kMaxSubsteps substeps of max_substep_s). The horizon itself runs on the horizon kernels of
// ball_dynamics.hpp: each horizon step has n = ceil(dt / horizon_max_substep_s) substeps (at most
// kMaxHorizonSubsteps), h = dt / n, and the state is propagated over pairs of substeps: one
// corrected-midpoint step of 2h for the mean and one covariance step of 2h with J at the pair's
// middle (the midpoint stage's velocity); a final unpaired substep gets steps of h. A horizon step that
// ends in the middle of a pair takes the cubic Hermite interpolant of the pair's ends (values and
// derivatives: p and v for the mean, Ppp and dPpp/dt = Ppv + Pvp for the position covariance):
//   x(mid) = (x_a + x_b)/2 + (2h/8) (x'_a - x'_b).
// Accuracy against independent references: docs/belief.md (Cost). Work: O(T n), no copies of the
// trajectory. L (lanes of the padded 3-vectors) is a layout choice only: both layouts give the same bits.
// Failure modes: invalid_argument (non-finite x or P, non-finite t0/dt, dt <= 0, t0 earlier than t_x by
// more than 1 s): `out` untouched. numerical (the propagation overflowed): every step of `out` is set to
// the (finite) belief at t0 - or at t_x if that one overflowed - with t0_s and dt_s set: a frozen belief.
template <typename Scalar, int T, int L = kHorizonLanes>
[[nodiscard]] inline PredictionStatus predict_belief_from_state(const BallTrackerModel<Scalar>& m,
                                                                const BallState<Scalar>& x0,
                                                                const BallCovariance<Scalar>& P0, Scalar t_x,
                                                                Scalar t0_s, Scalar dt_s,
                                                                BeliefTrajectory<Scalar, T>& out) noexcept {
  using V = LaneVec<Scalar, L>;
  using Blocks = BallCovarianceBlocks<Scalar, L>;
  if (!is_finite(t0_s) || !is_finite(dt_s) || !(dt_s > Scalar(0)) || !(t0_s >= t_x - Scalar(1)) ||
      !all_finite(x0) || !all_finite(P0))
    return PredictionStatus::invalid_argument;
  BallState<Scalar> x = x0;
  BallCovariance<Scalar> P = P0;
  detail::propagate(m, t0_s - t_x, x, P);
  if (!all_finite(x) || !all_finite(P)) {
    x = x0;
    P = P0;
  }
  const Scalar k = m.ball.drag_k();
  const Scalar q = m.settings.process_noise_m2_s3;
  int n = detail::substep_count(dt_s, m.settings.horizon_max_substep_s);
  if (n > kMaxHorizonSubsteps) n = kMaxHorizonSubsteps;
  const Scalar h = dt_s / static_cast<Scalar>(n);
  const Scalar h_pair = Scalar(2) * h;
  const Scalar hermite = h_pair / Scalar(8);
  const MidpointStepConstants<Scalar> mc_pair(h_pair), mc_single(h);
  const CovarianceStepConstants<Scalar> cs_pair(h_pair, q), cs_single(h, q);
  V g = V::Zero(), p = V::Zero(), v = V::Zero();
  g.template head<3>() = m.ball.gravity_m_s2;
  p.template head<3>() = x.template head<3>();
  v.template head<3>() = x.template tail<3>();
  Blocks c;
  load_covariance_blocks(P, c);
  out.t0_s = t0_s;
  out.dt_s = dt_s;
  out.steps[0].mean = p.template head<3>();
  out.steps[0].covariance = c.pp.template topRows<3>();

  const int total = T * n;  // substeps; the state is propagated over pairs of them
  MidpointStage<Scalar, L> st;
  Mat<Scalar, L, 3> pp_prev = c.pp, d_prev = c.pv + c.vp;
  int sub = 0;   // substeps since the last output step
  int next = 1;  // index of the next output step
  for (int i = 0; i + 2 <= total; i += 2) {
    const V p_prev = p, v_prev = v;
    corrected_midpoint_step(g, k, mc_pair, p, v, st);
    const Scalar inv_mid = st.speed_mid > Scalar(1e-9) ? Scalar(1) / st.speed_mid : Scalar(0);
    covariance_block_step(k, st.v_mid, st.speed_mid, inv_mid, cs_pair, c);
    const Mat<Scalar, L, 3> d = c.pv + c.vp;
    if (++sub == n) {  // an output step in the middle of the pair: cubic Hermite of both ends
      Gaussian3<Scalar>& o = out.steps[static_cast<std::size_t>(next++)];
      const V p_mid = Scalar(0.5) * (p_prev + p) + hermite * (v_prev - v);
      const Mat<Scalar, L, 3> pp_mid = Scalar(0.5) * (pp_prev + c.pp) + hermite * (d_prev - d);
      o.mean = p_mid.template head<3>();
      o.covariance = pp_mid.template topRows<3>();
      sub = 0;
    }
    if (++sub == n) {  // an output step at the end of the pair
      Gaussian3<Scalar>& o = out.steps[static_cast<std::size_t>(next++)];
      o.mean = p.template head<3>();
      o.covariance = c.pp.template topRows<3>();
      sub = 0;
    }
    pp_prev = c.pp;
    d_prev = d;
  }
  if (total % 2 != 0) {  // the last substep has no partner: a step of h, J at its midpoint
    corrected_midpoint_step(g, k, mc_single, p, v, st);
    const Scalar inv_mid = st.speed_mid > Scalar(1e-9) ? Scalar(1) / st.speed_mid : Scalar(0);
    covariance_block_step(k, st.v_mid, st.speed_mid, inv_mid, cs_single, c);
    Gaussian3<Scalar>& o = out.steps[static_cast<std::size_t>(T)];
    o.mean = p.template head<3>();
    o.covariance = c.pp.template topRows<3>();
  }
  // Finite at the end iff finite throughout (each step feeds the next; overflow propagates to inf/NaN).
  if (!all_finite(p) || !all_finite(v) || !blocks_finite(c)) {
    const Gaussian3<Scalar> frozen = out.steps[0];
    for (int s = 1; s <= T; ++s) out.steps[static_cast<std::size_t>(s)] = frozen;
    return PredictionStatus::numerical;
  }
  return PredictionStatus::ok;
}

// Predict from the tracker (state tracking only).
template <typename Scalar, int T, int L = kHorizonLanes>
[[nodiscard]] inline PredictionStatus predict_belief(const BallTrackerModel<Scalar>& m, const BallTrackerData<Scalar>& d,
                                                     Scalar t0_s, Scalar dt_s,
                                                     BeliefTrajectory<Scalar, T>& out) noexcept {
  if (d.state != TrackState::tracking) return PredictionStatus::no_track;
  return predict_belief_from_state<Scalar, T, L>(m, d.x, d.P, d.t_s, t0_s, dt_s, out);
}

// A plane n . p = offset (n need not be unit length; it is normalised).
template <typename Scalar>
struct Plane {
  Vec3<Scalar> normal = Vec3<Scalar>(Scalar(1), Scalar(0), Scalar(0));
  Scalar offset_m = Scalar(0);
};

enum class CrossingDirection : std::uint8_t {
  any = 0,
  decreasing,  // n . p goes from above offset to below (e.g. descending through a height)
  increasing,
};

// A predicted crossing: time (with its variance) and the crossing point's belief.
template <typename Scalar>
struct CrossingPrediction {
  Scalar time_s = Scalar(0);            // absolute time of the crossing
  Scalar time_variance_s2 = Scalar(0);  // first order: n^T Sigma_p n / (n . v)^2
  Gaussian3<Scalar> point{};            // crossing point; covariance (I - v n^T/(n.v)) Sigma_p (..)^T (in-plane)
  Vec3<Scalar> velocity_m_s = Vec3<Scalar>::Zero();  // predicted ball velocity at the crossing
};

// Scan forward from (x, P) at t_x in steps of `scan_step_s` up to `max_time_s` ahead (at most 4096
// steps; the step grows if needed), find the first crossing in `direction`, refine its time with two
// secant iterations, and linearise the crossing point's covariance. Failure: invalid_argument (bad
// plane/window), not_found (no crossing in the window, or the ball moves parallel to the plane),
// numerical. `out` is written only on ok.
template <typename Scalar>
[[nodiscard]] inline PredictionStatus predict_crossing_from_state(const BallTrackerModel<Scalar>& m,
                                                                  const BallState<Scalar>& x0,
                                                                  const BallCovariance<Scalar>& P0, Scalar t_x,
                                                                  const Plane<Scalar>& plane, CrossingDirection direction,
                                                                  Scalar max_time_s, Scalar scan_step_s,
                                                                  CrossingPrediction<Scalar>& out) noexcept {
  using std::abs;
  using std::ceil;
  using std::sqrt;
  const Scalar nn = plane.normal.norm();
  if (!all_finite(plane.normal) || !is_finite(plane.offset_m) || !(nn > Scalar(1e-9)) || !is_finite(max_time_s) ||
      !(max_time_s > Scalar(0)) || !is_finite(scan_step_s) || !(scan_step_s > Scalar(0)) || !all_finite(x0) ||
      !all_finite(P0))
    return PredictionStatus::invalid_argument;
  const Vec3<Scalar> n = plane.normal / nn;
  const Scalar offset = plane.offset_m / nn;
  constexpr int kMaxScan = 4096;
  Scalar steps_f = ceil(max_time_s / scan_step_s);
  if (!(steps_f >= Scalar(1))) steps_f = Scalar(1);
  if (steps_f > Scalar(kMaxScan)) steps_f = Scalar(kMaxScan);
  const int steps = static_cast<int>(steps_f);
  const Scalar h = max_time_s / steps_f;
  const Scalar k = m.ball.drag_k();
  const Scalar q = m.settings.process_noise_m2_s3;
  const Vec3<Scalar>& g = m.ball.gravity_m_s2;

  Vec3<Scalar> p = x0.template head<3>();
  Vec3<Scalar> v = x0.template tail<3>();
  BallCovariance<Scalar> P = P0;
  Scalar s_prev = n.dot(p) - offset;
  Scalar t = t_x;
  for (int i = 0; i < steps; ++i) {
    const Vec3<Scalar> p_old = p, v_old = v;
    const BallCovariance<Scalar> P_old = P;
    rk4_step(g, k, h, p, v);
    const Scalar s = n.dot(p) - offset;
    const bool crossed = (direction == CrossingDirection::decreasing)   ? (s_prev > Scalar(0) && s <= Scalar(0))
                         : (direction == CrossingDirection::increasing) ? (s_prev < Scalar(0) && s >= Scalar(0))
                                                                        : ((s_prev > Scalar(0)) != (s > Scalar(0)));
    if (!crossed) {
      // Covariance follows the mean only while scanning (cheaply: one STM product per scan step).
      const Vec3<Scalar> v_mid = v_old + (Scalar(0.5) * h) * ball_acceleration(g, k, v_old);
      propagate_covariance(k, v_mid, h, q, P);
      s_prev = s;
      t += h;
      if (!all_finite(p) || !all_finite(v)) return PredictionStatus::numerical;
      continue;
    }
    // Secant refinement of tau in (0, h] from the step's start.
    Scalar a = Scalar(0), fa = s_prev, b = h, fb = s;
    for (int it = 0; it < 3; ++it) {
      const Scalar denom = fa - fb;
      if (!(abs(denom) > Scalar(0))) break;
      Scalar c = a + (b - a) * fa / denom;
      if (!(c >= Scalar(0)) || !(c <= h)) c = Scalar(0.5) * (a + b);
      Vec3<Scalar> pc = p_old, vc = v_old;
      rk4_step(g, k, c, pc, vc);
      const Scalar fc = n.dot(pc) - offset;
      a = b;
      fa = fb;
      b = c;
      fb = fc;
    }
    const Scalar tau = b;
    Vec3<Scalar> pc = p_old, vc = v_old;
    BallCovariance<Scalar> Pc = P_old;
    propagate_step(g, k, tau, q, pc, vc, Pc);
    const Scalar nv = n.dot(vc);
    if (!(abs(nv) > Scalar(1e-6))) return PredictionStatus::not_found;
    const Mat3<Scalar> Sp = Pc.template topLeftCorner<3, 3>();
    Mat3<Scalar> G = Mat3<Scalar>::Identity();
    G.noalias() -= (vc / nv) * n.transpose();
    CrossingPrediction<Scalar> res;
    res.time_s = t + tau;
    res.time_variance_s2 = n.dot(Sp * n) / (nv * nv);
    res.point.mean = pc;
    Mat3<Scalar> cov;
    cov.noalias() = G * Sp * G.transpose();
    res.point.covariance = Scalar(0.5) * (cov + cov.transpose());
    res.velocity_m_s = vc;
    if (!all_finite(res.point.mean) || !all_finite(res.point.covariance) || !is_finite(res.time_s) ||
        !is_finite(res.time_variance_s2))
      return PredictionStatus::numerical;
    out = res;
    return PredictionStatus::ok;
  }
  return PredictionStatus::not_found;
}

template <typename Scalar>
[[nodiscard]] inline PredictionStatus predict_crossing(const BallTrackerModel<Scalar>& m, const BallTrackerData<Scalar>& d,
                                                       const Plane<Scalar>& plane, CrossingDirection direction,
                                                       Scalar max_time_s, Scalar scan_step_s,
                                                       CrossingPrediction<Scalar>& out) noexcept {
  if (d.state != TrackState::tracking) return PredictionStatus::no_track;
  return predict_crossing_from_state(m, d.x, d.P, d.t_s, plane, direction, max_time_s, scan_step_s, out);
}

// Height band [z_low, z_high] (m) on the way down: `entry` is the descending crossing of z_high (or the
// current point when the ball is already inside the band), `exit` the descending crossing of z_low.
// Failure: as predict_crossing; not_found when the ball does not reach z_low within the window.
template <typename Scalar>
[[nodiscard]] inline PredictionStatus predict_height_band(const BallTrackerModel<Scalar>& m,
                                                          const BallTrackerData<Scalar>& d, Scalar z_low_m,
                                                          Scalar z_high_m, Scalar max_time_s, Scalar scan_step_s,
                                                          CrossingPrediction<Scalar>& entry,
                                                          CrossingPrediction<Scalar>& exit) noexcept {
  if (!is_finite(z_low_m) || !is_finite(z_high_m) || !(z_low_m < z_high_m)) return PredictionStatus::invalid_argument;
  if (d.state != TrackState::tracking) return PredictionStatus::no_track;
  const Plane<Scalar> low{Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(1)), z_low_m};
  const Plane<Scalar> high{Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(1)), z_high_m};
  CrossingPrediction<Scalar> lo, hi;
  const PredictionStatus s_lo =
      predict_crossing_from_state(m, d.x, d.P, d.t_s, low, CrossingDirection::decreasing, max_time_s, scan_step_s, lo);
  if (s_lo != PredictionStatus::ok) return s_lo;
  if (d.x(2) <= z_high_m) {
    hi.time_s = d.t_s;
    hi.time_variance_s2 = Scalar(0);
    hi.point = tracker_position_belief(d);
    hi.velocity_m_s = d.x.template tail<3>();
  } else {
    const PredictionStatus s_hi = predict_crossing_from_state(m, d.x, d.P, d.t_s, high, CrossingDirection::decreasing,
                                                              max_time_s, scan_step_s, hi);
    if (s_hi != PredictionStatus::ok) return s_hi;
  }
  entry = hi;
  exit = lo;
  return PredictionStatus::ok;
}

}  // namespace retro::belief
