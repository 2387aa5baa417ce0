#pragma once
// BallTracker: an extended Kalman filter on ballistic flight with gravity and quadratic drag
// (ball_dynamics.hpp), state x = (p, v) in R^6, measurement z = p + noise.
//
// Life cycle (TrackState):
//   no_track      nothing seen yet (or reset()).
//   initialising  collecting `init_observations` valid, mutually consistent observations; then a
//                 least-squares fit of p(t) = p0 + v0 (t - t_last) + a/2 (t - t_last)^2 per axis
//                 (a = gravity + drag at the first-pass velocity) gives x and its exact LS covariance.
//                 A fit whose residual chi-square exceeds the 99.9% quantile drops its oldest sample.
//   tracking      every valid observation is predicted to its stamp (RK4 substeps, bounded) and fused
//                 if its innovation passes the chi-square gate (3 dof, default 99.9%: 16.27).
//   lost          after `max_coast_s` without a fused observation or `max_consecutive_outliers`
//                 gated-out observations in a row. The last belief is kept (finite) for inspection; the
//                 next valid observation starts a new initialisation.
// Rejected inputs (invalid flag, NaN/inf, |coordinate| > max_abs_position_m, stamp not after the last
// accepted stamp, outliers, a non-positive-definite innovation covariance) leave x, P and t untouched.
//
// Model/data split: BallTrackerModel (immutable parameters) + BallTrackerData (state and workspace);
// free functions tracker_update / tracker_reset / tracker_check_timeout. BallTracker bundles the two.
#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>

#include "retro/belief/ball_dynamics.hpp"
#include "retro/belief/gaussian3.hpp"
#include "retro/belief/observation.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

inline constexpr int kMaxInitObservations = 8;  // capacity of the initialisation buffer
inline constexpr int kMaxSubsteps = 64;          // bound on RK4 substeps of one prediction

enum class TrackState : std::uint8_t { no_track = 0, initialising, tracking, lost };

enum class TrackerStatus : std::uint8_t {
  ok = 0,             // observation fused into the track
  initialising,       // observation stored for initialisation (no track yet)
  track_started,      // observation completed the initialisation: state is now `tracking`
  not_visible,        // valid == false: nothing changed (a lost-track timeout may still apply)
  rejected_non_finite,
  rejected_out_of_range,   // |coordinate| > max_abs_position_m
  rejected_time,           // stamp not strictly after the last accepted stamp (or non-finite)
  rejected_outlier,        // failed the chi-square gate
  rejected_numerical,      // innovation covariance not positive definite (state untouched)
  track_lost,              // the track was declared lost by this call; this observation (if valid) was
                           // kept as the first sample of a new initialisation
};

[[nodiscard]] constexpr const char* to_string(TrackState s) noexcept {
  switch (s) {
    case TrackState::no_track: return "no_track";
    case TrackState::initialising: return "initialising";
    case TrackState::tracking: return "tracking";
    case TrackState::lost: return "lost";
  }
  return "unknown";
}

[[nodiscard]] constexpr const char* to_string(TrackerStatus s) noexcept {
  switch (s) {
    case TrackerStatus::ok: return "ok";
    case TrackerStatus::initialising: return "initialising";
    case TrackerStatus::track_started: return "track_started";
    case TrackerStatus::not_visible: return "not_visible";
    case TrackerStatus::rejected_non_finite: return "rejected_non_finite";
    case TrackerStatus::rejected_out_of_range: return "rejected_out_of_range";
    case TrackerStatus::rejected_time: return "rejected_time";
    case TrackerStatus::rejected_outlier: return "rejected_outlier";
    case TrackerStatus::rejected_numerical: return "rejected_numerical";
    case TrackerStatus::track_lost: return "track_lost";
  }
  return "unknown";
}

template <typename Scalar>
struct TrackerSettings {
  Scalar measurement_sigma_m = Scalar(0.003);      // camera noise, m (1 sigma per axis)
  Scalar process_noise_m2_s3 = Scalar(0.01);       // white-acceleration spectral density (spin, wind)
  Scalar gate_chi2 = Scalar(16.27);                // innovation gate, chi-square 3 dof (99.9%)
  int init_observations = 4;                       // 3 .. kMaxInitObservations
  Scalar max_abs_position_m = Scalar(20);          // absurd-position bound per coordinate
  Scalar max_speed_m_s = Scalar(40);               // an initial fit faster than this is rejected
  Scalar max_coast_s = Scalar(0.3);                // longest gap without a fused observation
  int max_consecutive_outliers = 5;                // more in a row: the track is lost
  Scalar max_substep_s = Scalar(0.005);            // RK4 substep bound between observations
  Scalar horizon_max_substep_s = Scalar(0.01);     // RK4 substep bound per belief-trajectory step
};

template <typename Scalar>
struct BallTrackerModel {
  BallParams<Scalar> ball{};
  TrackerSettings<Scalar> settings{};
};

template <typename Scalar>
struct BallTrackerData {
  TrackState state = TrackState::no_track;
  BallState<Scalar> x = BallState<Scalar>::Zero();                 // filtered (p, v) at t_s
  BallCovariance<Scalar> P = BallCovariance<Scalar>::Identity();   // its covariance
  Scalar t_s = Scalar(0);                // time of x (last fused or initialising observation)
  Scalar last_stamp_s = Scalar(0);       // last accepted stamp (for the monotonicity check)
  bool has_stamp = false;
  Scalar last_nis = Scalar(0);           // normalised innovation squared of the last gated observation
  int consecutive_outliers = 0;
  int init_count = 0;
  std::array<Vec3<Scalar>, kMaxInitObservations> init_p{};
  std::array<Scalar, kMaxInitObservations> init_t{};
  std::uint32_t fused = 0;               // counters since reset (wrap around)
  std::uint32_t rejected = 0;
};

// Forget everything (state no_track). Never fails.
template <typename Scalar>
inline void tracker_reset(BallTrackerData<Scalar>& d) noexcept {
  d = BallTrackerData<Scalar>{};
}

namespace detail {

// 99.9% chi-square quantiles for 3 (n - 2) degrees of freedom, n = 3 .. 8.
template <typename Scalar>
[[nodiscard]] constexpr Scalar init_residual_bound(int n) noexcept {
  constexpr double table[6] = {16.27, 22.46, 27.88, 32.91, 37.70, 42.31};
  const int i = n < 3 ? 0 : (n > 8 ? 5 : n - 3);
  return static_cast<Scalar>(table[i]);
}

// Number of RK4 substeps for a gap of |dt| seconds: ceil(|dt| / max_substep), in [1, kMaxSubsteps].
template <typename Scalar>
[[nodiscard]] inline int substep_count(Scalar dt, Scalar max_substep) noexcept {
  using std::abs;
  using std::ceil;
  const Scalar h = max_substep > Scalar(1e-6) ? max_substep : Scalar(1e-6);
  const Scalar n = ceil(abs(dt) / h);
  if (!(n >= Scalar(1))) return 1;
  if (n >= Scalar(kMaxSubsteps)) return kMaxSubsteps;
  return static_cast<int>(n);
}

// Propagate (x, P) by dt seconds in a bounded number of substeps.
template <typename Scalar>
inline void propagate(const BallTrackerModel<Scalar>& m, Scalar dt, BallState<Scalar>& x,
                      BallCovariance<Scalar>& P) noexcept {
  if (dt == Scalar(0)) return;
  const int n = substep_count(dt, m.settings.max_substep_s);
  const Scalar h = dt / static_cast<Scalar>(n);
  const Scalar k = m.ball.drag_k();
  Vec3<Scalar> p = x.template head<3>();
  Vec3<Scalar> v = x.template tail<3>();
  for (int i = 0; i < n; ++i) propagate_step(m.ball.gravity_m_s2, k, h, m.settings.process_noise_m2_s3, p, v, P);
  x.template head<3>() = p;
  x.template tail<3>() = v;
}

// Least-squares fit of the buffered observations (see the header comment). Returns false when the
// fit is inconsistent (residual chi-square above bound, too fast, or degenerate time spread).
template <typename Scalar>
[[nodiscard]] inline bool fit_initial_state(const BallTrackerModel<Scalar>& m, const BallTrackerData<Scalar>& d,
                                            BallState<Scalar>& x, BallCovariance<Scalar>& P) noexcept {
  const int n = d.init_count;
  const Scalar t_ref = d.init_t[static_cast<std::size_t>(n - 1)];
  // Normal equations of [1 tau] (tau = t - t_ref): same for all axes.
  Scalar s0 = Scalar(0), s1 = Scalar(0), s2 = Scalar(0);
  for (int i = 0; i < n; ++i) {
    const Scalar tau = d.init_t[static_cast<std::size_t>(i)] - t_ref;
    s0 += Scalar(1);
    s1 += tau;
    s2 += tau * tau;
  }
  const Scalar det = s0 * s2 - s1 * s1;
  if (!(det > Scalar(1e-12))) return false;
  Vec3<Scalar> accel = m.ball.gravity_m_s2;
  Vec3<Scalar> p0 = Vec3<Scalar>::Zero(), v0 = Vec3<Scalar>::Zero();
  Scalar chi2 = Scalar(0);
  const Scalar var = m.settings.measurement_sigma_m * m.settings.measurement_sigma_m;
  for (int pass = 0; pass < 2; ++pass) {
    Vec3<Scalar> b0 = Vec3<Scalar>::Zero(), b1 = Vec3<Scalar>::Zero();
    for (int i = 0; i < n; ++i) {
      const Scalar tau = d.init_t[static_cast<std::size_t>(i)] - t_ref;
      const Vec3<Scalar> z = d.init_p[static_cast<std::size_t>(i)] - (Scalar(0.5) * tau * tau) * accel;
      b0 += z;
      b1 += tau * z;
    }
    p0 = (s2 * b0 - s1 * b1) / det;
    v0 = (s0 * b1 - s1 * b0) / det;
    // Second pass: constant acceleration = gravity + drag at the first-pass velocity (mid-window).
    const Scalar t_mid = Scalar(0.5) * (d.init_t[0] - t_ref);
    accel = ball_acceleration(m.ball.gravity_m_s2, m.ball.drag_k(), Vec3<Scalar>(v0 + t_mid * accel));
  }
  for (int i = 0; i < n; ++i) {
    const Scalar tau = d.init_t[static_cast<std::size_t>(i)] - t_ref;
    const Vec3<Scalar> r = d.init_p[static_cast<std::size_t>(i)] - p0 - tau * v0 - (Scalar(0.5) * tau * tau) * accel;
    chi2 += r.squaredNorm() / var;
  }
  if (!(chi2 <= init_residual_bound<Scalar>(n))) return false;
  if (!(v0.norm() <= m.settings.max_speed_m_s)) return false;
  if (!all_finite(p0) || !all_finite(v0)) return false;
  x.template head<3>() = p0;
  x.template tail<3>() = v0;
  // Cov(p0, v0) = var (A^T A)^-1 per axis; inverse of [[s0 s1][s1 s2]].
  P.setZero();
  const Scalar cpp = var * s2 / det, cpv = -var * s1 / det, cvv = var * s0 / det;
  for (int a = 0; a < 3; ++a) {
    P(a, a) = cpp;
    P(a, a + 3) = cpv;
    P(a + 3, a) = cpv;
    P(a + 3, a + 3) = cvv;
  }
  return true;
}

template <typename Scalar>
inline void start_initialisation(BallTrackerData<Scalar>& d, const Observation<Scalar>& obs) noexcept {
  d.init_count = 1;
  d.init_p[0] = obs.position_m;
  d.init_t[0] = obs.t_s;
  d.consecutive_outliers = 0;
}

}  // namespace detail

// Declare the track lost when more than max_coast_s passed since its last fused observation.
// Returns true when this call changed the state to lost. Non-finite now_s: no change, false.
template <typename Scalar>
inline bool tracker_check_timeout(const BallTrackerModel<Scalar>& m, BallTrackerData<Scalar>& d, Scalar now_s) noexcept {
  if (!is_finite(now_s)) return false;
  if (d.state == TrackState::tracking && now_s - d.t_s > m.settings.max_coast_s) {
    d.state = TrackState::lost;
    return true;
  }
  if (d.state == TrackState::initialising && d.init_count > 0 &&
      now_s - d.init_t[static_cast<std::size_t>(d.init_count - 1)] > m.settings.max_coast_s) {
    d.state = TrackState::lost;  // stale partial initialisation
    d.init_count = 0;
    return true;
  }
  return false;
}

// Process one observation. Failure modes: every rejected_* status leaves x, P, t_s and the state
// unchanged (only counters and last_nis move). track_lost: the old track was dropped (its last x, P stay
// readable) and obs began a new initialisation. Bounded: at most kMaxSubsteps RK4 steps.
template <typename Scalar>
[[nodiscard]] inline TrackerStatus tracker_update(const BallTrackerModel<Scalar>& m, BallTrackerData<Scalar>& d,
                                                  const Observation<Scalar>& obs) noexcept {
  if (!obs.valid) return TrackerStatus::not_visible;
  if (!is_finite(obs.t_s) || (d.has_stamp && !(obs.t_s > d.last_stamp_s))) {
    ++d.rejected;
    return TrackerStatus::rejected_time;
  }
  if (!all_finite(obs.position_m)) {
    ++d.rejected;
    return TrackerStatus::rejected_non_finite;
  }
  if (!(obs.position_m.cwiseAbs().maxCoeff() <= m.settings.max_abs_position_m)) {
    ++d.rejected;
    return TrackerStatus::rejected_out_of_range;
  }

  const bool timed_out = tracker_check_timeout(m, d, obs.t_s);

  if (d.state == TrackState::no_track || d.state == TrackState::lost) {
    d.has_stamp = true;
    d.last_stamp_s = obs.t_s;
    detail::start_initialisation(d, obs);
    d.state = TrackState::initialising;
    return timed_out ? TrackerStatus::track_lost : TrackerStatus::initialising;
  }

  if (d.state == TrackState::initialising) {
    d.has_stamp = true;
    d.last_stamp_s = obs.t_s;
    int need = m.settings.init_observations;
    need = need < 3 ? 3 : (need > kMaxInitObservations ? kMaxInitObservations : need);
    if (d.init_count >= kMaxInitObservations) {  // cannot happen with need <= capacity; keep it safe
      d.init_count = kMaxInitObservations - 1;
    }
    d.init_p[static_cast<std::size_t>(d.init_count)] = obs.position_m;
    d.init_t[static_cast<std::size_t>(d.init_count)] = obs.t_s;
    ++d.init_count;
    if (d.init_count < need) return TrackerStatus::initialising;
    BallState<Scalar> x;
    BallCovariance<Scalar> P;
    if (detail::fit_initial_state(m, d, x, P)) {
      d.x = x;
      d.P = P;
      d.t_s = obs.t_s;
      d.state = TrackState::tracking;
      d.consecutive_outliers = 0;
      d.init_count = 0;
      ++d.fused;
      return TrackerStatus::track_started;
    }
    // Inconsistent window: drop the oldest sample and keep collecting.
    for (int i = 1; i < d.init_count; ++i) {
      d.init_p[static_cast<std::size_t>(i - 1)] = d.init_p[static_cast<std::size_t>(i)];
      d.init_t[static_cast<std::size_t>(i - 1)] = d.init_t[static_cast<std::size_t>(i)];
    }
    --d.init_count;
    return TrackerStatus::initialising;
  }

  // Tracking: predict to the stamp, gate, fuse.
  BallState<Scalar> x = d.x;
  BallCovariance<Scalar> P = d.P;
  detail::propagate(m, obs.t_s - d.t_s, x, P);
  const Vec3<Scalar> y = obs.position_m - x.template head<3>();
  Mat3<Scalar> S = P.template topLeftCorner<3, 3>();
  S.diagonal().array() += m.settings.measurement_sigma_m * m.settings.measurement_sigma_m;
  const Eigen::LLT<Mat3<Scalar>> llt(S);
  if (llt.info() != Eigen::Success || !all_finite(x) || !all_finite(P)) {
    ++d.rejected;
    return TrackerStatus::rejected_numerical;
  }
  // W = L^-1 [Ppp Ppv] (3x6), e = L^-1 y; K S K^T = W^T W, K y = W^T e.
  Mat<Scalar, 3, 6> W = P.template topRows<3>();
  llt.matrixL().solveInPlace(W);
  Vec3<Scalar> e = y;
  llt.matrixL().solveInPlace(e);
  const Scalar nis = e.squaredNorm();
  d.last_nis = nis;
  if (!(nis <= m.settings.gate_chi2)) {
    ++d.rejected;
    ++d.consecutive_outliers;
    if (d.consecutive_outliers > m.settings.max_consecutive_outliers) {
      d.state = TrackState::lost;
      d.has_stamp = true;
      d.last_stamp_s = obs.t_s;
      detail::start_initialisation(d, obs);
      d.state = TrackState::initialising;
      return TrackerStatus::track_lost;
    }
    return TrackerStatus::rejected_outlier;
  }
  x.noalias() += W.transpose() * e;
  P.noalias() -= W.transpose() * W;
  P = Scalar(0.5) * (P + P.transpose()).eval();
  if (!all_finite(x) || !all_finite(P)) {
    ++d.rejected;
    return TrackerStatus::rejected_numerical;
  }
  d.x = x;
  d.P = P;
  d.t_s = obs.t_s;
  d.has_stamp = true;
  d.last_stamp_s = obs.t_s;
  d.consecutive_outliers = 0;
  ++d.fused;
  return TrackerStatus::ok;
}

// Current position belief (at data.t_s). Meaningful in state tracking (and lost: the last belief).
template <typename Scalar>
[[nodiscard]] inline Gaussian3<Scalar> tracker_position_belief(const BallTrackerData<Scalar>& d) noexcept {
  Gaussian3<Scalar> g;
  g.mean = d.x.template head<3>();
  g.covariance = d.P.template topLeftCorner<3, 3>();
  return g;
}

// Convenience bundle of model + data.
template <typename Scalar>
struct BallTracker {
  BallTrackerModel<Scalar> model{};
  BallTrackerData<Scalar> data{};
  [[nodiscard]] TrackerStatus update(const Observation<Scalar>& obs) noexcept { return tracker_update(model, data, obs); }
  void reset() noexcept { tracker_reset(data); }
  [[nodiscard]] TrackState state() const noexcept { return data.state; }
};

}  // namespace retro::belief
