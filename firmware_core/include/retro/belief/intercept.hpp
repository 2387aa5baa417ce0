#pragma once
// Intercept choice: where and when the arm should meet the ball.
//
// Reachability test (a precomputed workspace model of the Panda, documented in docs/belief.md): a point
// p is reachable with margin when its depth
//   depth(p) = min( |p - shoulder| - min_reach,  max_reach - |p - shoulder|,  p_z - min_height ) - margin
// is >= 0: a spherical shell around the shoulder (joint 2 axis, (0, 0, 0.333) m in the base frame; the
// Panda's catalogue reach is 0.855 m), above the table/floor plane, shrunk by a margin.
//
// Criterion (InterceptCriterion):
//   earliest  the first predicted time t >= now + min_lead_time_s at which the mean is reachable with
//             margin (the ball is caught as soon as it is inside the workspace; the arm gets at least
//             min_lead_time_s to move). Default.
//   deepest   among reachable times, the one whose mean is deepest inside the workspace (most robust to
//             prediction error, later catch).
// The choice reports the belief of the ball position (mean, covariance) at the chosen time, the time,
// its depth, and a status; when no time in the window is reachable: status unreachable, and the point
// reported is the closest approach to reachability (largest depth, negative) for diagnostics.
#include <cmath>
#include <cstdint>
#include <limits>

#include "retro/belief/ball_dynamics.hpp"
#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/gaussian3.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

template <typename Scalar>
struct WorkspaceModel {
  Vec3<Scalar> shoulder_m = Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(0.333));  // Panda joint 2 axis
  Scalar min_reach_m = Scalar(0.30);   // closer to the shoulder the arm folds into itself
  Scalar max_reach_m = Scalar(0.80);   // catalogue 0.855 m, minus the ball/hand radius
  Scalar min_height_m = Scalar(0.10);  // table / floor plane (base frame z), m
  Scalar margin_m = Scalar(0.05);
};

// Signed depth inside the workspace (m); >= 0 means reachable with margin. NaN input gives -inf.
template <typename Scalar>
[[nodiscard]] inline Scalar workspace_depth(const WorkspaceModel<Scalar>& ws, const Vec3<Scalar>& p) noexcept {
  if (!all_finite(p)) return -std::numeric_limits<Scalar>::infinity();
  const Scalar r = (p - ws.shoulder_m).norm();
  Scalar d = r - ws.min_reach_m;
  if (ws.max_reach_m - r < d) d = ws.max_reach_m - r;
  if (p(2) - ws.min_height_m < d) d = p(2) - ws.min_height_m;
  return d - ws.margin_m;
}

enum class InterceptCriterion : std::uint8_t { earliest = 0, deepest };

template <typename Scalar>
struct InterceptSettings {
  WorkspaceModel<Scalar> workspace{};
  InterceptCriterion criterion = InterceptCriterion::earliest;
  Scalar min_lead_time_s = Scalar(0.15);  // the arm needs at least this long to get there
  Scalar max_time_s = Scalar(1.5);        // search window after `now`
  Scalar scan_step_s = Scalar(0.005);     // scan resolution (at most kMaxInterceptScan steps)
};

inline constexpr int kMaxInterceptScan = 2048;

enum class InterceptStatus : std::uint8_t {
  ok = 0,
  unreachable,       // no predicted time in the window is reachable; `point` is the closest approach
  no_track,          // the tracker is not tracking
  invalid_argument,  // non-finite now, bad settings
  numerical,
  ik_infeasible,     // verify_intercept_ik: the chosen point failed the inverse-kinematics check
};

[[nodiscard]] constexpr const char* to_string(InterceptStatus s) noexcept {
  switch (s) {
    case InterceptStatus::ok: return "ok";
    case InterceptStatus::unreachable: return "unreachable";
    case InterceptStatus::no_track: return "no_track";
    case InterceptStatus::invalid_argument: return "invalid_argument";
    case InterceptStatus::numerical: return "numerical";
    case InterceptStatus::ik_infeasible: return "ik_infeasible";
  }
  return "unknown";
}

template <typename Scalar>
struct InterceptChoice {
  InterceptStatus status = InterceptStatus::no_track;
  Scalar time_s = Scalar(0);        // absolute intercept time
  Gaussian3<Scalar> point{};        // ball position belief at time_s
  Vec3<Scalar> velocity_m_s = Vec3<Scalar>::Zero();  // predicted ball velocity there (hand orientation)
  Scalar depth_m = Scalar(0);       // workspace_depth(point.mean)
  int horizon_index = -1;           // for the BeliefTrajectory overload: index of the chosen step
};

namespace detail {
// Keeps the running choice while scanning; `better` implements the criterion.
template <typename Scalar>
struct InterceptScan {
  bool found = false;
  Scalar best_depth = std::numeric_limits<Scalar>::lowest();        // of reachable candidates
  Scalar closest_depth = std::numeric_limits<Scalar>::lowest();     // of any candidate
  InterceptChoice<Scalar> chosen{};
  InterceptChoice<Scalar> closest{};
  // Returns true when the scan may stop (earliest criterion satisfied).
  bool offer(InterceptCriterion criterion, const InterceptChoice<Scalar>& c) noexcept {
    if (c.depth_m > closest_depth) {
      closest_depth = c.depth_m;
      closest = c;
    }
    if (c.depth_m >= Scalar(0)) {
      if (!found || (criterion == InterceptCriterion::deepest && c.depth_m > best_depth)) {
        found = true;
        best_depth = c.depth_m;
        chosen = c;
      }
      return criterion == InterceptCriterion::earliest;
    }
    return false;
  }
  [[nodiscard]] InterceptChoice<Scalar> result() const noexcept {
    InterceptChoice<Scalar> r = found ? chosen : closest;
    r.status = found ? InterceptStatus::ok : InterceptStatus::unreachable;
    return r;
  }
};
}  // namespace detail

// Choose among the steps of a belief trajectory (t >= now + min_lead_time_s, t <= now + max_time_s).
// Failure modes: invalid_argument (non-finite now), unreachable (see above); `out` is always written
// (finite). O(T).
template <typename Scalar, int T>
[[nodiscard]] inline InterceptStatus choose_intercept(const InterceptSettings<Scalar>& s,
                                                      const BeliefTrajectory<Scalar, T>& traj, Scalar now_s,
                                                      InterceptChoice<Scalar>& out) noexcept {
  out = InterceptChoice<Scalar>{};
  if (!is_finite(now_s) || !is_finite(traj.t0_s) || !is_finite(traj.dt_s)) {
    out.status = InterceptStatus::invalid_argument;
    return out.status;
  }
  detail::InterceptScan<Scalar> scan;
  for (int k = 0; k <= T; ++k) {
    const Scalar t = traj.time_at(k);
    if (t < now_s + s.min_lead_time_s || t > now_s + s.max_time_s) continue;
    InterceptChoice<Scalar> c;
    c.time_s = t;
    c.point = traj[k];
    if (k < T) c.velocity_m_s = (traj[k + 1].mean - traj[k].mean) / traj.dt_s;
    else if (k > 0) c.velocity_m_s = (traj[k].mean - traj[k - 1].mean) / traj.dt_s;
    c.depth_m = workspace_depth(s.workspace, c.point.mean);
    c.horizon_index = k;
    if (scan.offer(s.criterion, c)) break;
  }
  out = scan.result();
  if (!scan.found && scan.closest.horizon_index < 0) out.depth_m = Scalar(0);  // empty window: finite
  return out.status;
}

// Choose by scanning the tracker's prediction forward from max(now, t_filter) + min_lead_time_s to
// now + max_time_s in steps of scan_step_s (at most kMaxInterceptScan steps; the step grows if needed).
// Failure modes: no_track, invalid_argument, numerical, unreachable; `out` is always written (finite).
template <typename Scalar>
[[nodiscard]] inline InterceptStatus choose_intercept(const BallTrackerModel<Scalar>& m, const BallTrackerData<Scalar>& d,
                                                      const InterceptSettings<Scalar>& s, Scalar now_s,
                                                      InterceptChoice<Scalar>& out) noexcept {
  using std::ceil;
  out = InterceptChoice<Scalar>{};
  if (d.state != TrackState::tracking) {
    out.status = InterceptStatus::no_track;
    return out.status;
  }
  if (!is_finite(now_s) || !is_finite(s.max_time_s) || !is_finite(s.min_lead_time_s) || !(s.scan_step_s > Scalar(0)) ||
      !(s.max_time_s > s.min_lead_time_s) || !(now_s >= d.t_s - Scalar(1))) {
    out.status = InterceptStatus::invalid_argument;
    return out.status;
  }
  const Scalar t_start = now_s + s.min_lead_time_s;
  const Scalar t_end = now_s + s.max_time_s;
  BallState<Scalar> x = d.x;
  BallCovariance<Scalar> P = d.P;
  detail::propagate(m, t_start - d.t_s, x, P);
  Scalar n_f = ceil((t_end - t_start) / s.scan_step_s);
  if (n_f > Scalar(kMaxInterceptScan)) n_f = Scalar(kMaxInterceptScan);
  if (!(n_f >= Scalar(1))) n_f = Scalar(1);
  const int n = static_cast<int>(n_f);
  const Scalar h = (t_end - t_start) / n_f;
  const Scalar k = m.ball.drag_k();
  Vec3<Scalar> p = x.template head<3>(), v = x.template tail<3>();
  detail::InterceptScan<Scalar> scan;
  for (int i = 0; i <= n; ++i) {
    if (i > 0) propagate_step(m.ball.gravity_m_s2, k, h, m.settings.process_noise_m2_s3, p, v, P);
    if (!all_finite(p) || !all_finite(P)) {
      out.status = InterceptStatus::numerical;
      return out.status;
    }
    InterceptChoice<Scalar> c;
    c.time_s = t_start + static_cast<Scalar>(i) * h;
    c.point.mean = p;
    c.point.covariance = P.template topLeftCorner<3, 3>();
    c.velocity_m_s = v;
    c.depth_m = workspace_depth(s.workspace, p);
    if (scan.offer(s.criterion, c)) break;
    if (p(2) < s.workspace.min_height_m - Scalar(1)) break;  // far below the table: nothing later is reachable
  }
  out = scan.result();
  return out.status;
}

// Reachability of a single predicted crossing (tracker predict_crossing or gmm_predict_intercept):
// ok when its time is in [now + min_lead_time_s, now + max_time_s] and its mean is reachable with
// margin, else unreachable; invalid_argument for non-finite input. `out` always written (finite).
template <typename Scalar>
[[nodiscard]] inline InterceptStatus intercept_from_crossing(const InterceptSettings<Scalar>& s,
                                                             const CrossingPrediction<Scalar>& c, Scalar now_s,
                                                             InterceptChoice<Scalar>& out) noexcept {
  out = InterceptChoice<Scalar>{};
  if (!is_finite(now_s) || !is_finite(c.time_s) || !all_finite(c.point.mean) || !all_finite(c.point.covariance)) {
    out.status = InterceptStatus::invalid_argument;
    return out.status;
  }
  out.time_s = c.time_s;
  out.point = c.point;
  out.velocity_m_s = all_finite(c.velocity_m_s) ? c.velocity_m_s : Vec3<Scalar>::Zero();
  out.depth_m = workspace_depth(s.workspace, c.point.mean);
  const bool in_window = c.time_s >= now_s + s.min_lead_time_s && c.time_s <= now_s + s.max_time_s;
  out.status = (in_window && out.depth_m >= Scalar(0)) ? InterceptStatus::ok : InterceptStatus::unreachable;
  return out.status;
}

}  // namespace retro::belief
