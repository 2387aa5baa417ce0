// Cost of the belief hot path: one EKF observation update plus the full belief-trajectory prediction
// for T = 100 (target < 5 us), its parts, the Gaussian KL and GMM inference. The baseline, measured in
// the same run, is one 6x6 covariance product Q = F P F^T (the unit of work of a naive EKF step); each
// benchmark reports its thread CPU time per iteration and that time in baseline units ("x_baseline").
// The *_OldRk4 benchmarks run the horizon as it was before the horizon kernels (RK4 and
// propagate_covariance on every substep, predict_belief_rk4_reference below), so the speed-up is a
// same-run ratio.
#include <benchmark/benchmark.h>

#include <ctime>
#include <memory>
#include <vector>
#include <random>

#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/gmm_predictor.hpp"
#include "retro/belief/kl_divergence.hpp"
#include "retro_tools/ball_flight_sim.hpp"

namespace {

namespace rb = retro::belief;
namespace rt = retro::tools;

double g_baseline_ns = 0.0;

double cpu_ns() {  // thread CPU time (the machine may be shared; wall time would measure the neighbours)
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
}

// Sets counter "x_baseline" = CPU time per iteration / baseline CPU time.
void report(benchmark::State& state, double start_cpu_ns) {
  const double per_iter = (cpu_ns() - start_cpu_ns) / static_cast<double>(state.iterations());
  state.counters["cpu_ns_per_iter"] = per_iter;
  if (g_baseline_ns > 0.0) state.counters["x_baseline"] = per_iter / g_baseline_ns;
}

// Baseline: Q = F P F^T for fixed 6x6 F, P (fixed input: repeated P = F P F^T would decay to denormals).
void BM_Baseline_CovarianceProduct6(benchmark::State& state) {
  Eigen::Matrix<double, 6, 6> F = Eigen::Matrix<double, 6, 6>::Identity(), P = Eigen::Matrix<double, 6, 6>::Identity(), Q;
  F.topRightCorner<3, 3>().diagonal().setConstant(0.01);
  P(0, 3) = P(3, 0) = 0.1;
  const double start = cpu_ns();
  for (auto _ : state) {
    benchmark::DoNotOptimize(P);
    Q.noalias() = F * P * F.transpose();
    benchmark::DoNotOptimize(Q);
  }
  g_baseline_ns = (cpu_ns() - start) / static_cast<double>(state.iterations());
  state.counters["cpu_ns_per_iter"] = g_baseline_ns;
}
BENCHMARK(BM_Baseline_CovarianceProduct6)->Iterations(2000000);

struct Fixture {
  rb::BallTrackerModel<double> model;
  rb::BallTrackerData<double> tracking;  // a track 20 frames in
  rb::Observation<double> next;
  Fixture() {
    rt::FlightParams f;
    f.drag_k = model.ball.drag_k();
    std::mt19937_64 rng(1);
    const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
    const auto frames = rt::observe_flight(f, th, rt::CameraSpec{}, 0.3, rng);
    for (int i = 0; i < 20; ++i) (void)rb::tracker_update(model, tracking, {frames[i].t_s, frames[i].position_m, true});
    next = {frames[20].t_s, frames[20].position_m, true};
  }
};

// The previous predict_belief horizon loop (same gap bridging, RK4 + one covariance step per substep),
// kept here as the cost reference.
template <int T>
rb::PredictionStatus predict_belief_rk4_reference(const rb::BallTrackerModel<double>& m, const rb::BallTrackerData<double>& d,
                                                  double t0_s, double dt_s, rb::BeliefTrajectory<double, T>& out) {
  if (d.state != rb::TrackState::tracking) return rb::PredictionStatus::no_track;
  rb::BallState<double> x = d.x;
  rb::BallCovariance<double> P = d.P;
  rb::detail::propagate(m, t0_s - d.t_s, x, P);
  const double k = m.ball.drag_k();
  const double q = m.settings.process_noise_m2_s3;
  int n = rb::detail::substep_count(dt_s, m.settings.horizon_max_substep_s);
  if (n > rb::kMaxHorizonSubsteps) n = rb::kMaxHorizonSubsteps;
  const double h = dt_s / n;
  Eigen::Vector3d p = x.head<3>(), v = x.tail<3>();
  out.t0_s = t0_s;
  out.dt_s = dt_s;
  out.steps[0].mean = p;
  out.steps[0].covariance = P.topLeftCorner<3, 3>();
  for (int s = 1; s <= T; ++s) {
    for (int i = 0; i < n; ++i) rb::propagate_step(m.ball.gravity_m_s2, k, h, q, p, v, P);
    out.steps[static_cast<std::size_t>(s)].mean = p;
    out.steps[static_cast<std::size_t>(s)].covariance = P.topLeftCorner<3, 3>();
  }
  return retro::all_finite(p) && retro::all_finite(P) ? rb::PredictionStatus::ok : rb::PredictionStatus::numerical;
}

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

void BM_UpdatePlusHorizon100(benchmark::State& state) {
  const auto& fx = fixture();
  auto traj = std::make_unique<rb::BeliefTrajectory<double, 100>>();
  rb::BallTrackerData<double> d;
  const double start = cpu_ns();
  for (auto _ : state) {
    d = fx.tracking;
    benchmark::DoNotOptimize(rb::tracker_update(fx.model, d, fx.next));
    benchmark::DoNotOptimize(rb::predict_belief(fx.model, d, fx.next.t_s, 0.01, *traj));
    benchmark::DoNotOptimize(traj->steps[100].covariance(0, 0));
  }
  report(state, start);
}
BENCHMARK(BM_UpdatePlusHorizon100);

void BM_UpdateOnly(benchmark::State& state) {
  const auto& fx = fixture();
  rb::BallTrackerData<double> d;
  const double start = cpu_ns();
  for (auto _ : state) {
    d = fx.tracking;
    benchmark::DoNotOptimize(rb::tracker_update(fx.model, d, fx.next));
    benchmark::DoNotOptimize(d.x(0));
  }
  report(state, start);
}
BENCHMARK(BM_UpdateOnly);

void BM_Horizon100Only(benchmark::State& state) {
  const auto& fx = fixture();
  auto traj = std::make_unique<rb::BeliefTrajectory<double, 100>>();
  const double start = cpu_ns();
  for (auto _ : state) {
    benchmark::DoNotOptimize(rb::predict_belief(fx.model, fx.tracking, fx.tracking.t_s, 0.01, *traj));
    benchmark::DoNotOptimize(traj->steps[100].covariance(0, 0));
  }
  report(state, start);
}
BENCHMARK(BM_Horizon100Only);

void BM_UpdatePlusHorizon100_OldRk4(benchmark::State& state) {
  const auto& fx = fixture();
  auto traj = std::make_unique<rb::BeliefTrajectory<double, 100>>();
  rb::BallTrackerData<double> d;
  const double start = cpu_ns();
  for (auto _ : state) {
    d = fx.tracking;
    benchmark::DoNotOptimize(rb::tracker_update(fx.model, d, fx.next));
    benchmark::DoNotOptimize(predict_belief_rk4_reference(fx.model, d, fx.next.t_s, 0.01, *traj));
    benchmark::DoNotOptimize(traj->steps[100].covariance(0, 0));
  }
  report(state, start);
}
BENCHMARK(BM_UpdatePlusHorizon100_OldRk4);

void BM_Horizon100Only_OldRk4(benchmark::State& state) {
  const auto& fx = fixture();
  auto traj = std::make_unique<rb::BeliefTrajectory<double, 100>>();
  const double start = cpu_ns();
  for (auto _ : state) {
    benchmark::DoNotOptimize(predict_belief_rk4_reference(fx.model, fx.tracking, fx.tracking.t_s, 0.01, *traj));
    benchmark::DoNotOptimize(traj->steps[100].covariance(0, 0));
  }
  report(state, start);
}
BENCHMARK(BM_Horizon100Only_OldRk4);

void BM_KlGaussian3(benchmark::State& state) {
  rb::Gaussian3<double> p, q;
  p.covariance << 2e-4, 1e-5, 0, 1e-5, 3e-4, 2e-5, 0, 2e-5, 1e-4;
  q.covariance = 1.3 * p.covariance;
  q.mean << 0.01, -0.02, 0.005;
  const double start = cpu_ns();
  for (auto _ : state) {
    benchmark::DoNotOptimize(rb::kl_divergence(p, q));
    benchmark::ClobberMemory();
  }
  report(state, start);
}
BENCHMARK(BM_KlGaussian3);

void BM_GmmRegress12(benchmark::State& state) {
  // A synthetic 12-component model (the shipped file's size); inference cost does not depend on values.
  auto model = std::make_unique<rb::InterceptGmm<double>>();
  std::vector<double> v = {rb::kGmmMagic, rb::kGmmVersion, 12, 6, 3, 1, 0, 0, 0.45, 0, 1, 0, 0, 0, 1};
  for (int c = 0; c < 12; ++c) {
    v.push_back(1.0 / 12);
    for (int i = 0; i < 9; ++i) v.push_back(0.1 * (i + c));
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j) v.push_back(i == j ? 1.0 + 0.1 * c : 0.05);
  }
  if (rb::gmm_load(v.data(), v.size(), *model) != rb::GmmStatus::ok) state.SkipWithError("model did not load");
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Constant(0.4);
  Eigen::Vector3d m;
  Eigen::Matrix3d C;
  const double start = cpu_ns();
  for (auto _ : state) {
    benchmark::DoNotOptimize(rb::gmm_regress(*model, x, m, C));
    benchmark::DoNotOptimize(m(0));
  }
  report(state, start);
}
BENCHMARK(BM_GmmRegress12);

}  // namespace

BENCHMARK_MAIN();
