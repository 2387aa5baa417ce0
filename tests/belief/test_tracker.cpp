// BallTracker, belief trajectory, plane crossing and intercept choice.
// References: the host tools' adaptive Dormand-Prince flight simulator (independent of the core's
// fixed-step RK4) and closed forms (drag-free ballistics, chi-square quantiles).
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/gmm_predictor.hpp"
#include "retro/belief/intercept.hpp"
#include "retro/belief/intercept_ik.hpp"
#include "retro/model/panda.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"
#include "retro_tools/ball_flight_sim.hpp"
#include "retro_tools/number_file.hpp"
#include "retro_test/draw3.hpp"

namespace {

namespace rb = retro::belief;
namespace rt = retro::tools;
using Model = rb::BallTrackerModel<double>;
using Data = rb::BallTrackerData<double>;

rt::FlightParams flight_for(const Model& m) {
  rt::FlightParams f;
  f.drag_k = m.ball.drag_k();
  f.gravity = m.ball.gravity_m_s2;
  return f;
}

rb::Observation<double> obs_of(const rt::CameraFrame& f) { return {f.t_s, f.position_m, f.valid}; }

// Feed frames until the track is up; returns the index of the frame that started it (or -1).
int start_track(const Model& m, Data& d, const std::vector<rt::CameraFrame>& frames) {
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (rb::tracker_update(m, d, obs_of(frames[i])) == rb::TrackerStatus::track_started) return static_cast<int>(i);
  return -1;
}

TEST(BallDynamics, DragConstantAndDragFreeRk4IsExact) {
  rb::BallParams<double> b;
  const double k_expected = 1.2 * 0.5 * M_PI * 0.033 * 0.033 / (2.0 * 0.057);
  EXPECT_NEAR(b.drag_k(), k_expected, 1e-15);
  // Without drag, RK4 integrates the quadratic p(t) exactly.
  Eigen::Vector3d p(1, 2, 3), v(-4, 0.5, 5);
  const Eigen::Vector3d p0 = p, v0 = v;
  for (int i = 0; i < 50; ++i) rb::rk4_step<double>(b.gravity_m_s2, 0.0, 0.01, p, v);
  const Eigen::Vector3d pe = p0 + 0.5 * v0 + 0.5 * b.gravity_m_s2 * 0.25;
  EXPECT_LT((p - pe).norm(), 1e-12);
}

TEST(BallDynamics, MeanMatchesReferenceIntegratorWithDrag) {
  Model m;
  const auto f = flight_for(m);
  rt::FlightState x0;
  x0 << 3.0, 0.2, 1.4, -6.0, -0.3, 2.5;
  rb::BallState<double> x = x0;
  rb::BallCovariance<double> P = rb::BallCovariance<double>::Identity() * 1e-6;
  rb::detail::propagate(m, 0.8, x, P);
  const rt::FlightState ref = rt::integrate_flight(f, x0, 0.8);
  EXPECT_LT((x.head<3>() - ref.head<3>()).norm(), 1e-6);  // 160 RK4 substeps of 5 ms
  EXPECT_LT((x.tail<3>() - ref.tail<3>()).norm(), 1e-6);
}

TEST(BallDynamics, CovarianceMatchesFiniteDifferenceTransition) {
  // Propagated covariance (q = 0) equals Phi P Phi^T with Phi from central differences of the reference flow.
  Model m;
  m.settings.process_noise_m2_s3 = 0.0;
  const auto f = flight_for(m);
  rt::FlightState x0;
  x0 << 3.0, 0.2, 1.4, -9.0, 1.0, 3.0;
  const double t = 0.5;
  Eigen::Matrix<double, 6, 6> Phi;
  for (int j = 0; j < 6; ++j) {
    rt::FlightState a = x0, b = x0;
    a(j) += 1e-5;
    b(j) -= 1e-5;
    Phi.col(j) = (rt::integrate_flight(f, a, t, 1e-13) - rt::integrate_flight(f, b, t, 1e-13)) / 2e-5;
  }
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i) = n01(rng);
  const Eigen::Matrix<double, 6, 6> P0 = 1e-4 * (A * A.transpose()) + 1e-6 * Eigen::Matrix<double, 6, 6>::Identity();
  rb::BallState<double> x = x0;
  rb::BallCovariance<double> P = P0;
  rb::detail::propagate(m, t, x, P);
  const Eigen::Matrix<double, 6, 6> Pref = Phi * P0 * Phi.transpose();
  EXPECT_LT((P - Pref).norm() / Pref.norm(), 1e-5);
}

struct NeesRun {
  std::vector<double> sum;  // per step since track start
  std::vector<int> count;
};

TEST(BallTracker, NeesConsistencyOver500Throws) {
  // 500 throws, 100 Hz camera, 3 mm noise; NEES of the 6-D state after every fused frame. The truth has
  // no process noise, so the filter runs with a matching tiny q.
  Model m;
  m.settings.process_noise_m2_s3 = 1e-6;
  m.settings.gate_chi2 = 1e9;  // no outliers here; the gate's 0.1% false alarms would skip NEES samples
  const auto f = flight_for(m);
  rt::ThrowSpec spec;
  rt::CameraSpec cam;
  std::mt19937_64 rng(2024);
  constexpr int kRuns = 500;
  constexpr int kSteps = 50;  // first 0.5 s of each track
  std::vector<double> sum(kSteps, 0.0);
  std::vector<int> count(kSteps, 0);
  int started = 0;
  for (int r = 0; r < kRuns; ++r) {
    const auto th = rt::sample_throw(spec, f, rng);
    const auto frames = rt::observe_flight(f, th, cam, 0.6, rng);
    Data d;
    const int s0 = start_track(m, d, frames);
    ASSERT_GE(s0, 0);
    ++started;
    for (int k = 0; k < kSteps; ++k) {
      const std::size_t i = static_cast<std::size_t>(s0 + k);
      if (k > 0) {
        if (i >= frames.size()) break;
        ASSERT_EQ(rb::tracker_update(m, d, obs_of(frames[i])), rb::TrackerStatus::ok);
      }
      const Eigen::Matrix<double, 6, 1> e = d.x - frames[i].true_state;
      sum[static_cast<std::size_t>(k)] += e.dot(d.P.ldlt().solve(e));
      ++count[static_cast<std::size_t>(k)];
    }
  }
  EXPECT_EQ(started, kRuns);
  // 95% band of the mean of 500 chi-square(6) variables: chi2(3000) quantiles / 500 (Wilson-Hilferty).
  auto wh = [](double dof, double z) { return dof * std::pow(1 - 2 / (9 * dof) + z * std::sqrt(2 / (9 * dof)), 3); };
  const double lo = wh(6.0 * kRuns, -1.959964) / kRuns, hi = wh(6.0 * kRuns, 1.959964) / kRuns;
  double avg = 0.0;
  int inside = 0, steps = 0;
  for (int k = 0; k < kSteps; ++k) {
    if (count[static_cast<std::size_t>(k)] < kRuns) continue;
    const double mk = sum[static_cast<std::size_t>(k)] / count[static_cast<std::size_t>(k)];
    avg += mk;
    inside += (mk >= lo && mk <= hi) ? 1 : 0;
    ++steps;
  }
  avg /= steps;
  std::printf("NEES over %d throws: average of per-step means %.3f (95%% band [%.3f, %.3f]), %d/%d steps inside\n",
              kRuns, avg, lo, hi, inside, steps);
  EXPECT_GE(steps, 40);
  EXPECT_GE(avg, lo);
  EXPECT_LE(avg, hi);
  EXPECT_GE(inside, (steps * 80) / 100);
}

TEST(BallTracker, StatesAndStatusesThroughTheLifeCycle) {
  Model m;
  Data d;
  EXPECT_EQ(d.state, rb::TrackState::no_track);
  const auto f = flight_for(m);
  std::mt19937_64 rng(5);
  const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
  const auto frames = rt::observe_flight(f, th, rt::CameraSpec{}, 0.5, rng);
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[0])), rb::TrackerStatus::initialising);
  EXPECT_EQ(d.state, rb::TrackState::initialising);
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[1])), rb::TrackerStatus::initialising);
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[2])), rb::TrackerStatus::initialising);
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[3])), rb::TrackerStatus::track_started);
  EXPECT_EQ(d.state, rb::TrackState::tracking);
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[4])), rb::TrackerStatus::ok);
  rb::Observation<double> invisible = obs_of(frames[5]);
  invisible.valid = false;
  EXPECT_EQ(rb::tracker_update(m, d, invisible), rb::TrackerStatus::not_visible);
  // Long dropout: the timeout declares the track lost, the next observation restarts initialisation.
  EXPECT_FALSE(rb::tracker_check_timeout(m, d, frames[4].t_s + 0.1));
  EXPECT_TRUE(rb::tracker_check_timeout(m, d, frames[4].t_s + 0.31));
  EXPECT_EQ(d.state, rb::TrackState::lost);
  EXPECT_TRUE(retro::all_finite(d.x));
  rb::BeliefTrajectory<double, 10> traj;
  EXPECT_EQ(rb::predict_belief(m, d, 0.0, 0.01, traj), rb::PredictionStatus::no_track);
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[40])), rb::TrackerStatus::initialising);
  EXPECT_EQ(d.state, rb::TrackState::initialising);
  rb::tracker_reset(d);
  EXPECT_EQ(d.state, rb::TrackState::no_track);
  EXPECT_STREQ(rb::to_string(rb::TrackerStatus::rejected_outlier), "rejected_outlier");
  EXPECT_STREQ(rb::to_string(rb::TrackState::lost), "lost");
}

TEST(BallTracker, BadInputNeverCorruptsTheBelief) {
  Model m;
  Data d;
  const auto f = flight_for(m);
  std::mt19937_64 rng(11);
  const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
  const auto frames = rt::observe_flight(f, th, rt::CameraSpec{}, 0.6, rng);
  const int s0 = start_track(m, d, frames);
  ASSERT_GE(s0, 0);
  for (int i = s0 + 1; i < s0 + 10; ++i) ASSERT_EQ(rb::tracker_update(m, d, obs_of(frames[static_cast<std::size_t>(i)])), rb::TrackerStatus::ok);
  const Data before = d;
  const std::size_t next = static_cast<std::size_t>(s0 + 10);
  auto same = [&](const Data& a) {
    return a.state == before.state && a.x == before.x && a.P == before.P && a.t_s == before.t_s;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  rb::Observation<double> o = obs_of(frames[next]);
  o.position_m(1) = nan;
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_non_finite);
  o = obs_of(frames[next]);
  o.position_m(2) = -inf;
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_non_finite);
  o = obs_of(frames[next]);
  o.position_m(0) = 1e6;
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_out_of_range);
  o = obs_of(frames[next]);
  o.t_s = nan;
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_time);
  o = obs_of(frames[next - 3]);  // backwards in time
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_time);
  o = obs_of(frames[next - 1]);  // duplicate stamp
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_time);
  o = obs_of(frames[next]);
  o.position_m(0) += 0.3;  // outlier
  EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_outlier);
  EXPECT_TRUE(same(d));
  // A burst of 3 outliers is survived; the track then continues.
  for (std::size_t i = next + 1; i < next + 4; ++i) {
    o = obs_of(frames[i]);
    o.position_m(2) -= 0.4;
    EXPECT_EQ(rb::tracker_update(m, d, o), rb::TrackerStatus::rejected_outlier);
  }
  EXPECT_EQ(rb::tracker_update(m, d, obs_of(frames[next + 4])), rb::TrackerStatus::ok);
  EXPECT_LT((d.x.head<3>() - frames[next + 4].true_position_m).norm(), 0.01);
  // A long burst (more than max_consecutive_outliers) loses the track; the belief stays finite.
  rb::TrackerStatus last = rb::TrackerStatus::ok;
  for (std::size_t i = next + 5; i < next + 12; ++i) {
    o = obs_of(frames[i]);
    o.position_m(1) += 0.5;
    last = rb::tracker_update(m, d, o);
    if (last == rb::TrackerStatus::track_lost) break;
  }
  EXPECT_EQ(last, rb::TrackerStatus::track_lost);
  EXPECT_EQ(d.state, rb::TrackState::initialising);
  EXPECT_TRUE(retro::all_finite(d.x) && retro::all_finite(d.P));
}

TEST(BallTracker, InitialisationSkipsAnOutlierInItsWindow) {
  Model m;
  Data d;
  const auto f = flight_for(m);
  std::mt19937_64 rng(13);
  const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
  auto frames = rt::observe_flight(f, th, rt::CameraSpec{}, 0.4, rng);
  frames[0].position_m.x() += 0.5;  // first sample wrong: the fit fails, the oldest sample is dropped
  const int s0 = start_track(m, d, frames);
  EXPECT_EQ(s0, 4);
  EXPECT_LT((d.x.head<3>() - frames[4].true_position_m).norm(), 0.01);
}

TEST(BallTracker, DropoutsAndOutliersStillTrack) {
  Model m;
  const auto f = flight_for(m);
  rt::CameraSpec cam;
  cam.dropout_probability = 0.2;
  cam.outlier_probability = 0.05;
  std::mt19937_64 rng(17);
  int good = 0;
  for (int r = 0; r < 50; ++r) {
    const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
    const auto frames = rt::observe_flight(f, th, cam, 0.6, rng);
    Data d;
    for (const auto& fr : frames) {
      const auto st = rb::tracker_update(m, d, obs_of(fr));
      if (fr.outlier && d.state == rb::TrackState::tracking) {
        EXPECT_NE(st, rb::TrackerStatus::ok) << "outlier fused";
      }
      EXPECT_TRUE(retro::all_finite(d.x) && retro::all_finite(d.P));
    }
    // Compare with the truth at the filter's time (the last frames may be dropouts or outliers).
    for (const auto& fr : frames)
      if (fr.t_s == d.t_s && d.state == rb::TrackState::tracking && (d.x.head<3>() - fr.true_position_m).norm() < 0.01) ++good;
  }
  EXPECT_GE(good, 48);
}

TEST(BeliefTrajectory, MatchesReferenceFlightAndGrowsUncertainty) {
  Model m;
  const auto f = flight_for(m);
  std::mt19937_64 rng(19);
  const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
  const auto frames = rt::observe_flight(f, th, rt::CameraSpec{}, 0.3, rng);
  Data d;
  for (const auto& fr : frames) (void)rb::tracker_update(m, d, obs_of(fr));
  ASSERT_EQ(d.state, rb::TrackState::tracking);
  rb::BeliefTrajectory<double, 100> traj;
  const double t0 = d.t_s + 0.004;
  ASSERT_EQ(rb::predict_belief(m, d, t0, 0.005, traj), rb::PredictionStatus::ok);
  EXPECT_EQ(traj.t0_s, t0);
  EXPECT_EQ(traj.dt_s, 0.005);
  for (int k = 0; k <= 100; k += 10) {
    const rt::FlightState ref = rt::integrate_flight(f, d.x, t0 - d.t_s + k * 0.005);  // same initial state
    EXPECT_LT((traj[k].mean - ref.head<3>()).norm(), 1e-6) << "k=" << k;
  }
  for (int k = 1; k <= 100; ++k) EXPECT_GT(traj[k].covariance.trace(), traj[k - 1].covariance.trace());
  // Invalid arguments leave the output untouched.
  const auto copy = traj;
  EXPECT_EQ(rb::predict_belief(m, d, t0, -0.01, traj), rb::PredictionStatus::invalid_argument);
  EXPECT_EQ(rb::predict_belief(m, d, std::numeric_limits<double>::quiet_NaN(), 0.01, traj),
            rb::PredictionStatus::invalid_argument);
  EXPECT_EQ(traj[50].mean, copy[50].mean);
}

TEST(BeliefTrajectory, UpdatePlusPredictionAllocationFreeAndBitIdentical) {
  Model m;
  const auto f = flight_for(m);
  std::mt19937_64 rng(23);
  const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
  rt::CameraSpec cam;
  cam.outlier_probability = 0.05;
  cam.dropout_probability = 0.05;
  const auto frames = rt::observe_flight(f, th, cam, 0.6, rng);
  auto run = [&](std::uint64_t& hash) {
    Data d;
    retro::test::BitHash h;
    auto traj = std::make_unique<rb::BeliefTrajectory<double, 100>>();
    rb::CrossingPrediction<double> c;
    rb::InterceptChoice<double> ic;
    const rb::InterceptSettings<double> is;
    RETRO_EXPECT_NO_ALLOCATION({
      for (const auto& fr : frames) {
        const auto st = rb::tracker_update(m, d, obs_of(fr));
        h.add(st);
        if (rb::predict_belief(m, d, fr.t_s, 0.01, *traj) == rb::PredictionStatus::ok) h.add(traj->steps[100].covariance);
        if (rb::predict_crossing(m, d, rb::Plane<double>{Eigen::Vector3d::UnitX(), 0.45}, rb::CrossingDirection::decreasing,
                                 2.0, 0.01, c) == rb::PredictionStatus::ok)
          h.add(c.point.mean);
        (void)rb::choose_intercept(m, d, is, fr.t_s, ic);
        h.add(ic.point.mean);
      }
    });
    h.add(d.x);
    h.add(d.P);
    hash = h.value();
  };
  std::uint64_t a = 0, b = 0;
  run(a);
  run(b);
  EXPECT_EQ(a, b);
}

// ---- Horizon accuracy (docs/belief.md, Cost) --------------------------------------------------------
// The previous horizon (RK4 and propagate_covariance on every substep), kept as the "before" figure.
template <int T>
void predict_rk4_per_substep(const Model& m, const rb::BallState<double>& x0, const rb::BallCovariance<double>& P0,
                             double dt, rb::BeliefTrajectory<double, T>& out) {
  const int n = std::min(rb::detail::substep_count(dt, m.settings.horizon_max_substep_s), rb::kMaxHorizonSubsteps);
  const double h = dt / n;
  Eigen::Vector3d p = x0.head<3>(), v = x0.tail<3>();
  rb::BallCovariance<double> P = P0;
  out.steps[0] = {p, P.topLeftCorner<3, 3>()};
  for (int s = 1; s <= T; ++s) {
    for (int i = 0; i < n; ++i) rb::propagate_step(m.ball.gravity_m_s2, m.ball.drag_k(), h, m.settings.process_noise_m2_s3, p, v, P);
    out.steps[static_cast<std::size_t>(s)] = {p, P.topLeftCorner<3, 3>()};
  }
}

// Reference covariance: the continuous Lyapunov equation P' = A P + P A^T + q [0 0; 0 I] along the flight,
// with A = df/dx by central differences of the host simulator's flight_derivative (not the core's
// Jacobian), both integrated together by classic RK4 in 0.1 ms steps. Returns Ppp at t0 + k dt.
std::vector<Eigen::Matrix3d> lyapunov_reference(const rt::FlightParams& f, const rb::BallState<double>& x0,
                                                const rb::BallCovariance<double>& P0, double q, double dt, int T) {
  using M6 = Eigen::Matrix<double, 6, 6>;
  auto jac = [&](const rt::FlightState& x) {
    M6 A;
    for (int j = 0; j < 6; ++j) {
      rt::FlightState a = x, b = x;
      const double e = 1e-6 * std::max(1.0, std::abs(x(j)));
      a(j) += e;
      b(j) -= e;
      A.col(j) = (rt::flight_derivative(f, a) - rt::flight_derivative(f, b)) / (2 * e);
    }
    return A;
  };
  M6 Qc = M6::Zero();
  Qc.bottomRightCorner<3, 3>() = q * Eigen::Matrix3d::Identity();
  auto dP = [&](const rt::FlightState& x, const M6& P) {
    const M6 A = jac(x);
    return M6(A * P + P * A.transpose() + Qc);
  };
  const int sub = static_cast<int>(std::lround(dt / 1e-4));
  const double h = dt / sub;
  rt::FlightState x = x0;
  M6 P = P0;
  std::vector<Eigen::Matrix3d> out{P.topLeftCorner<3, 3>()};
  for (int k = 1; k <= T; ++k) {
    for (int i = 0; i < sub; ++i) {
      const rt::FlightState k1 = rt::flight_derivative(f, x);
      const M6 l1 = dP(x, P);
      const rt::FlightState x2 = x + 0.5 * h * k1;
      const rt::FlightState k2 = rt::flight_derivative(f, x2);
      const M6 l2 = dP(x2, P + 0.5 * h * l1);
      const rt::FlightState x3 = x + 0.5 * h * k2;
      const rt::FlightState k3 = rt::flight_derivative(f, x3);
      const M6 l3 = dP(x3, P + 0.5 * h * l2);
      const rt::FlightState x4 = x + h * k3;
      const rt::FlightState k4 = rt::flight_derivative(f, x4);
      const M6 l4 = dP(x4, P + h * l3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      P += h / 6 * (l1 + 2 * l2 + 2 * l3 + l4);
    }
    out.push_back(P.topLeftCorner<3, 3>());
  }
  return out;
}

double kl3(const Eigen::Matrix3d& S0, const Eigen::Matrix3d& S1) {  // KL(N(0, S0) || N(0, S1)), by LU (independent)
  const Eigen::Matrix3d X = S1.inverse() * S0;
  return 0.5 * (X.trace() - 3.0 - std::log(S0.determinant() / S1.determinant()));
}

struct HorizonError {
  double mean_m = 0, cov_rel = 0, cov_kl = 0;  // worst over throws and steps
  void add(const rb::Gaussian3<double>& g, const Eigen::Vector3d& p_ref, const Eigen::Matrix3d& S_ref) {
    mean_m = std::max(mean_m, (g.mean - p_ref).norm());
    cov_rel = std::max(cov_rel, (g.covariance - S_ref).norm() / S_ref.norm());
    cov_kl = std::max(cov_kl, kl3(g.covariance, S_ref));
  }
};

// Worst errors of the horizon (now) and of the RK4-per-substep scheme it replaced (before) over throws
// from 3 to 25 m/s in random directions (upward ones included) with random positive definite P0.
void horizon_errors(double dt, double q, HorizonError& now, HorizonError& before) {
  constexpr int T = 100;
  Model m;
  m.settings.process_noise_m2_s3 = q;
  const auto f = flight_for(m);
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto a = std::make_unique<rb::BeliefTrajectory<double, T>>();
  auto b = std::make_unique<rb::BeliefTrajectory<double, T>>();
  for (int trial = 0; trial < 8; ++trial) {
    Eigen::Vector3d dir;
    do dir = retro::test::draw3(u, rng);
    while (dir.norm() > 1.0 || dir.norm() < 0.2);
    const double speed = trial == 0 ? 25.0 : 3.0 + 22.0 * (0.5 + 0.5 * u(rng));
    rb::BallState<double> x0;
    x0 << 3.0, 0.0, 1.4, speed * dir.normalized();
    Eigen::Matrix<double, 6, 6> A;
    for (int i = 0; i < 36; ++i) A(i) = u(rng);
    const rb::BallCovariance<double> P0 = 1e-5 * (A * A.transpose()) + 1e-6 * rb::BallCovariance<double>::Identity();
    ASSERT_EQ(rb::predict_belief_from_state(m, x0, P0, 0.0, 0.0, dt, *a), rb::PredictionStatus::ok);
    predict_rk4_per_substep(m, x0, P0, dt, *b);
    const auto ref = lyapunov_reference(f, x0, P0, q, dt, T);
    for (int k = 0; k <= T; ++k) {
      const rt::FlightState xr = rt::integrate_flight(f, x0, k * dt, 1e-13);
      now.add((*a)[k], xr.head<3>(), ref[static_cast<std::size_t>(k)]);
      before.add((*b)[k], xr.head<3>(), ref[static_cast<std::size_t>(k)]);
    }
  }
}

TEST(BeliefTrajectory, HorizonMatchesIndependentReferencesMeanAndCovariance) {
  // Mean against the adaptive Dormand-Prince flight (tol 1e-13); position covariance against the
  // Lyapunov reference above. dt = 10 ms (1 substep: every other step is a Hermite midpoint) and
  // 25 ms (3 substeps of 8.3 ms, the controller's case), T = 100, q = 0.01 (the default) and 0.
  for (const double dt : {0.01, 0.025}) {
    for (const double q : {0.01, 0.0}) {
      HorizonError now, before;
      horizon_errors(dt, q, now, before);
      std::printf("horizon dt %.3f s q %.2g: worst mean error %.3g m (RK4 per substep %.3g m), covariance "
                  "relative %.3g (%.3g), KL %.3g (%.3g)\n",
                  dt, q, now.mean_m, before.mean_m, now.cov_rel, before.cov_rel, now.cov_kl, before.cov_kl);
      // Measured (docs/belief.md): mean <= 38 nm (2.5 s at up to 25 m/s), covariance relative <= 1.6e-5,
      // KL <= 3.5e-10; the bounds leave a factor of about 3. The camera noise is 3 mm.
      EXPECT_LT(now.mean_m, 1.5e-7) << dt;
      EXPECT_LT(now.cov_rel, 5e-5) << dt;
      EXPECT_LT(now.cov_kl, 1e-9) << dt;
      if (q > 0.0) {
        EXPECT_LT(now.cov_rel, before.cov_rel) << dt;  // the noise integral is now J-aware
      }
    }
  }
}

TEST(BeliefTrajectory, DragFreeHorizonIsExact) {
  // Without drag the horizon kernels are exact: p0 + v0 t + g t^2/2 and
  // Ppp(t) = Ppp + t (Ppv + Pvp) + t^2 Pvv + q t^3/3 I (the Hermite midpoints interpolate a cubic exactly).
  Model m;
  m.ball.air_density_kg_m3 = 0.0;
  m.settings.process_noise_m2_s3 = 0.02;
  rb::BallState<double> x0;
  x0 << 3.0, 0.1, 1.2, -5.0, 0.2, 3.0;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i) = n01(rng);
  const rb::BallCovariance<double> P0 = 1e-5 * (A * A.transpose()) + 1e-6 * rb::BallCovariance<double>::Identity();
  for (const double dt : {0.01, 0.025}) {
    rb::BeliefTrajectory<double, 100> traj;
    ASSERT_EQ(rb::predict_belief_from_state(m, x0, P0, 0.0, 0.0, dt, traj), rb::PredictionStatus::ok);
    for (int k = 0; k <= 100; ++k) {
      const double t = k * dt;
      const Eigen::Vector3d pe = x0.head<3>() + t * x0.tail<3>() + 0.5 * t * t * m.ball.gravity_m_s2;
      const Eigen::Matrix3d Se = P0.topLeftCorner<3, 3>() + t * (P0.topRightCorner<3, 3>() + P0.bottomLeftCorner<3, 3>()) +
                                 t * t * P0.bottomRightCorner<3, 3>() +
                                 (0.02 * t * t * t / 3.0) * Eigen::Matrix3d::Identity();
      EXPECT_LT((traj[k].mean - pe).norm(), 1e-12) << k;
      EXPECT_LT((traj[k].covariance - Se).norm(), 1e-12 * Se.norm()) << k;
    }
  }
}

TEST(BeliefTrajectory, PaddedAndPlainLanesGiveTheSameBits) {
  // The horizon kernels run on 4-lane (one SIMD packet) or 3-lane vectors; the layout changes no bit.
  Model m;
  Data d;
  d.state = rb::TrackState::tracking;
  d.x << 3.0, 0.2, 1.4, -6.0, -0.3, 2.5;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n01;
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i) = n01(rng);
  d.P = 1e-5 * (A * A.transpose()) + 1e-6 * rb::BallCovariance<double>::Identity();
  auto a = std::make_unique<rb::BeliefTrajectory<double, 100>>();
  auto b = std::make_unique<rb::BeliefTrajectory<double, 100>>();
  for (const double dt : {0.01, 0.025, 0.02}) {
    ASSERT_EQ((rb::predict_belief<double, 100, 4>(m, d, 0.003, dt, *a)), rb::PredictionStatus::ok);
    ASSERT_EQ((rb::predict_belief<double, 100, 3>(m, d, 0.003, dt, *b)), rb::PredictionStatus::ok);
    retro::test::BitHash ha, hb;
    for (int k = 0; k <= 100; ++k) {
      ha.add((*a)[k].mean);
      ha.add((*a)[k].covariance);
      hb.add((*b)[k].mean);
      hb.add((*b)[k].covariance);
      EXPECT_EQ((*a)[k].covariance, (*a)[k].covariance.transpose()) << k;  // exactly symmetric
    }
    EXPECT_EQ(ha.value(), hb.value()) << dt;
  }
  rb::BallTrackerModel<float> mf;
  rb::BallTrackerData<float> df;
  df.state = rb::TrackState::tracking;
  df.x = d.x.cast<float>();
  df.P = d.P.cast<float>();
  auto fa = std::make_unique<rb::BeliefTrajectory<float, 20>>();
  auto fb = std::make_unique<rb::BeliefTrajectory<float, 20>>();
  ASSERT_EQ((rb::predict_belief<float, 20, 4>(mf, df, 0.0f, 0.025f, *fa)), rb::PredictionStatus::ok);
  ASSERT_EQ((rb::predict_belief<float, 20, 3>(mf, df, 0.0f, 0.025f, *fb)), rb::PredictionStatus::ok);
  for (int k = 0; k <= 20; ++k) {
    EXPECT_EQ((*fa)[k].mean, (*fb)[k].mean) << k;
    EXPECT_EQ((*fa)[k].covariance, (*fb)[k].covariance) << k;
  }
}

TEST(Crossing, DragFreeClosedForm) {
  // Without drag and noise the crossing of x = c is at t = (c - x0)/vx and z follows the parabola.
  Model m;
  m.ball.air_density_kg_m3 = 0.0;
  m.settings.process_noise_m2_s3 = 0.0;
  Data d;
  d.state = rb::TrackState::tracking;
  d.x << 3.0, 0.1, 1.2, -5.0, 0.2, 3.0;
  d.P = rb::BallCovariance<double>::Identity() * 1e-6;
  d.t_s = 2.0;
  rb::CrossingPrediction<double> c;
  ASSERT_EQ(rb::predict_crossing(m, d, rb::Plane<double>{Eigen::Vector3d(2, 0, 0), 0.9}, rb::CrossingDirection::decreasing,
                                 2.0, 0.01, c),
            rb::PredictionStatus::ok);
  const double t = (0.45 - 3.0) / -5.0;
  EXPECT_NEAR(c.time_s, 2.0 + t, 1e-9);
  EXPECT_NEAR(c.point.mean.x(), 0.45, 1e-9);
  EXPECT_NEAR(c.point.mean.y(), 0.1 + 0.2 * t, 1e-9);
  EXPECT_NEAR(c.point.mean.z(), 1.2 + 3.0 * t - 0.5 * 9.81 * t * t, 1e-9);
  // The point covariance lies in the plane: zero variance along the normal.
  EXPECT_NEAR(c.point.covariance(0, 0), 0.0, 1e-15);
  EXPECT_GT(c.time_variance_s2, 0.0);
  // Height band on the way down: z = 0.5 descending closed form.
  rb::CrossingPrediction<double> entry, exit;
  ASSERT_EQ(rb::predict_height_band(m, d, 0.5, 0.8, 2.0, 0.01, entry, exit), rb::PredictionStatus::ok);
  const double tz = (3.0 + std::sqrt(9.0 + 2 * 9.81 * (1.2 - 0.5))) / 9.81;
  EXPECT_NEAR(exit.time_s, 2.0 + tz, 1e-9);
  EXPECT_NEAR(exit.point.mean.z(), 0.5, 1e-9);
  EXPECT_LT(entry.time_s, exit.time_s);
  // Moving away from the plane: not found.
  EXPECT_EQ(rb::predict_crossing(m, d, rb::Plane<double>{Eigen::Vector3d::UnitX(), 4.0}, rb::CrossingDirection::decreasing,
                                 2.0, 0.01, c),
            rb::PredictionStatus::not_found);
  EXPECT_EQ(rb::predict_crossing(m, d, rb::Plane<double>{Eigen::Vector3d::Zero(), 4.0}, rb::CrossingDirection::any, 2.0,
                                 0.01, c),
            rb::PredictionStatus::invalid_argument);
}

TEST(Intercept, WorkspaceDepthAndCriteria) {
  rb::InterceptSettings<double> s;
  const auto& ws = s.workspace;
  // Independent geometry: a point 0.55 m in front of the shoulder, at shoulder height.
  EXPECT_NEAR(rb::workspace_depth(ws, Eigen::Vector3d(0.55, 0, 0.333)),
              std::min({0.55 - 0.30, 0.80 - 0.55, 0.333 - 0.10}) - 0.05, 1e-12);
  EXPECT_NEAR(rb::workspace_depth(ws, Eigen::Vector3d(0.0, 0.6, 0.333 + 0.4)), 0.80 - std::sqrt(0.52) - 0.05, 1e-12);
  EXPECT_LT(rb::workspace_depth(ws, Eigen::Vector3d(1.5, 0, 0.333)), 0.0);
  EXPECT_LT(rb::workspace_depth(ws, Eigen::Vector3d(0.5, 0, 0.05)), 0.0);  // below the table
  EXPECT_LT(rb::workspace_depth(ws, Eigen::Vector3d(0.0, 0.0, 0.4)), 0.0);  // inside the shoulder
  EXPECT_EQ(rb::workspace_depth(ws, Eigen::Vector3d(std::nan(""), 0, 0)), -std::numeric_limits<double>::infinity());

  // A drag-free straight-down-the-x-axis flight through the workspace, checked against the geometry.
  Model m;
  m.ball.air_density_kg_m3 = 0.0;
  Data d;
  d.state = rb::TrackState::tracking;
  // x0 is 1 mm past 3 m so that the line's two passes through mid-shell (x = +-0.55, mirror images about
  // the shoulder) are not an exact tie on the 5 ms grid (the first is 2 mm deeper): otherwise `deepest`
  // would be decided by the last bits of the predicted means.
  d.x << 3.001, 0.0, 0.333, -6.0, 0.0, 0.0;
  m.ball.gravity_m_s2.setZero();  // straight line: depth along x is piecewise linear, easy to check
  s.workspace.min_height_m = -10.0;  // only the shell matters on this line
  d.P = rb::BallCovariance<double>::Identity() * 1e-6;
  d.t_s = 0.0;
  rb::InterceptChoice<double> c;
  ASSERT_EQ(rb::choose_intercept(m, d, s, 0.0, c), rb::InterceptStatus::ok);
  // Enters the shrunk shell (r <= 0.75) at x = 0.75: t = 2.25 / 6 = 0.375 s (scan step 5 ms).
  EXPECT_NEAR(c.time_s, 0.375, 0.0051);
  EXPECT_GE(c.depth_m, 0.0);
  EXPECT_GT(c.point.covariance.trace(), 0.0);
  s.criterion = rb::InterceptCriterion::deepest;
  ASSERT_EQ(rb::choose_intercept(m, d, s, 0.0, c), rb::InterceptStatus::ok);
  // Deepest: r = 0.55 (mid-shell), x = 0.55, t = 2.45 / 6.
  EXPECT_NEAR(c.time_s, 2.45 / 6.0, 0.0051);
  EXPECT_NEAR(c.depth_m, 0.20, 0.031);
  // Same choice from a belief trajectory.
  rb::BeliefTrajectory<double, 200> traj;
  ASSERT_EQ(rb::predict_belief(m, d, 0.0, 0.005, traj), rb::PredictionStatus::ok);
  rb::InterceptChoice<double> c2;
  ASSERT_EQ(rb::choose_intercept(s, traj, 0.0, c2), rb::InterceptStatus::ok);
  EXPECT_NEAR(c2.time_s, c.time_s, 0.0051);
  EXPECT_EQ(c2.time_s, traj.time_at(c2.horizon_index));
  // A flight that passes 2 m to the side: unreachable, finite closest approach reported.
  d.x << 3.0, 2.0, 0.333, -6.0, 0.0, 0.0;
  EXPECT_EQ(rb::choose_intercept(m, d, s, 0.0, c), rb::InterceptStatus::unreachable);
  EXPECT_TRUE(retro::all_finite(c.point.mean));
  EXPECT_LT(c.depth_m, 0.0);
  d.state = rb::TrackState::lost;
  EXPECT_EQ(rb::choose_intercept(m, d, s, 0.0, c), rb::InterceptStatus::no_track);
  d.state = rb::TrackState::tracking;
  EXPECT_EQ(rb::choose_intercept(m, d, s, std::nan(""), c), rb::InterceptStatus::invalid_argument);
}

TEST(Intercept, InverseKinematicsFeasibilityCheck) {
  // Targets made by forward kinematics of random in-limit configurations are reachable; the IK answer is
  // checked by forward kinematics again and against the joint limits. Far or non-finite targets fail.
  const auto arm = retro::model::make_panda<double>();
  retro::model::ArmData<double> data;
  const rb::IkCheckSettings<double> s;
  const auto home = retro::model::panda_home<double>();
  std::mt19937_64 rng(31);
  int ok = 0;
  constexpr int kTargets = 100;
  for (int i = 0; i < kTargets; ++i) {
    retro::model::JointVec<double> q;
    for (int j = 0; j < 7; ++j) q(j) = std::uniform_real_distribution<double>(arm.q_min(j) + 0.1, arm.q_max(j) - 0.1)(rng);
    ASSERT_EQ(retro::model::forward_kinematics(arm, data, q), retro::model::ModelStatus::ok);
    const Eigen::Vector3d target = data.tcp_position;
    retro::model::JointVec<double> q_out;
    double residual = 0.0;
    if (rb::ik_position_feasible(arm, data, target, home, s, q_out, residual) != rb::IkStatus::ok) continue;
    ++ok;
    EXPECT_LE(residual, s.tolerance_m);
    EXPECT_TRUE(((q_out.array() >= arm.q_min.array() + s.limit_margin_rad - 1e-12) &&
                 (q_out.array() <= arm.q_max.array() - s.limit_margin_rad + 1e-12)).all());
    ASSERT_EQ(retro::model::forward_kinematics(arm, data, q_out), retro::model::ModelStatus::ok);
    EXPECT_LE((data.tcp_position - target).norm(), s.tolerance_m);
  }
  EXPECT_GE(ok, 95);
  retro::model::JointVec<double> q_out;
  double residual = 0.0;
  EXPECT_EQ(rb::ik_position_feasible(arm, data, Eigen::Vector3d(2.0, 0.0, 0.5), home, s, q_out, residual),
            rb::IkStatus::not_converged);
  EXPECT_GT(residual, 0.9);  // reach ~0.855 m from the shoulder: at least 2 - 0.86 - 0.2 away
  EXPECT_EQ(rb::ik_position_feasible(arm, data, Eigen::Vector3d(std::nan(""), 0.0, 0.5), home, s, q_out, residual),
            rb::IkStatus::invalid_input);
  EXPECT_TRUE(retro::all_finite(q_out));
  // verify_intercept_ik: a reachable choice stays ok, an out-of-reach one becomes ik_infeasible.
  rb::InterceptChoice<double> c;
  c.status = rb::InterceptStatus::ok;
  c.point.mean = Eigen::Vector3d(0.5, 0.1, 0.5);
  EXPECT_EQ(rb::verify_intercept_ik(arm, data, home, s, c, q_out), rb::InterceptStatus::ok);
  c.point.mean = Eigen::Vector3d(0.0, 0.0, 1.5);
  EXPECT_EQ(rb::verify_intercept_ik(arm, data, home, s, c, q_out), rb::InterceptStatus::ik_infeasible);
  RETRO_EXPECT_NO_ALLOCATION((void)rb::ik_position_feasible(arm, data, Eigen::Vector3d(0.4, 0.2, 0.6), home, s, q_out, residual));
}

}  // namespace
