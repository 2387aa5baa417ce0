// KL divergence (Gaussian closed form, mixture approximation) and the GMM predictor, with the table of
// intercept prediction error against time since release for the tracker and the GMM.
// References: Monte Carlo estimates with log-densities from Eigen's LU (independent of the Cholesky
// path), the 1-D closed form of the paper's appendix, conditional-Gaussian formulas by explicit inverse.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/LU>

#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/gmm_predictor.hpp"
#include "retro/belief/kl_divergence.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"
#include "retro_test/draw3.hpp"
#include "retro_tools/ball_flight_sim.hpp"
#include "retro_tools/number_file.hpp"

namespace {

namespace rb = retro::belief;
namespace rt = retro::tools;
using M3 = Eigen::Matrix3d;
using V3 = Eigen::Vector3d;

M3 random_spd(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> n01;
  M3 A;
  for (int i = 0; i < 9; ++i) A(i) = n01(rng);
  return scale * (A * A.transpose() + 0.1 * M3::Identity());
}
V3 random_vec(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> n01;
  return scale * retro::test::draw3(n01, rng);
}

double log_density_lu(const V3& x, const V3& m, const M3& S) {
  const Eigen::FullPivLU<M3> lu(S);
  const V3 d = x - m;
  return -0.5 * d.dot(lu.solve(d)) - 0.5 * std::log(lu.determinant()) - 1.5 * std::log(2 * M_PI);
}

V3 sample(std::mt19937_64& rng, const V3& m, const M3& S) {
  std::normal_distribution<double> n01;
  const M3 L = S.llt().matrixL();
  return m + L * retro::test::draw3(n01, rng);
}

TEST(KlGaussian, ZeroForEqualExactly) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    rb::Gaussian3<double> g{random_vec(rng, 1.0), random_spd(rng, 1e-3)};
    rb::KlStatus st;
    EXPECT_EQ(rb::kl_divergence(g, g, st), 0.0);
    EXPECT_EQ(st, rb::KlStatus::ok);
  }
}

TEST(KlGaussian, DiagonalMatchesOneDimensionalClosedForm) {
  // Paper appendix: KL = ln(s2/s1) + (s1^2 + (m1-m2)^2)/(2 s2^2) - 1/2, summed over independent axes.
  const V3 m1(0.1, -0.2, 0.3), m2(0.0, 0.1, 0.25), s1(0.01, 0.02, 0.03), s2(0.02, 0.015, 0.05);
  double ref = 0.0;
  for (int i = 0; i < 3; ++i)
    ref += std::log(s2(i) / s1(i)) + (s1(i) * s1(i) + (m1(i) - m2(i)) * (m1(i) - m2(i))) / (2 * s2(i) * s2(i)) - 0.5;
  rb::Gaussian3<double> p{m1, s1.cwiseAbs2().asDiagonal()}, q{m2, s2.cwiseAbs2().asDiagonal()};
  EXPECT_NEAR(rb::kl_divergence(p, q), ref, 1e-10 * ref);
}

TEST(KlGaussian, AgreesWithMonteCarloWithinConfidenceInterval) {
  std::mt19937_64 rng(3);
  constexpr int kSamples = 200000;
  for (int pair = 0; pair < 6; ++pair) {
    const rb::Gaussian3<double> p{random_vec(rng, 0.05), random_spd(rng, 1e-3)};
    const rb::Gaussian3<double> q{random_vec(rng, 0.05), random_spd(rng, 1e-3)};
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < kSamples; ++i) {
      const V3 x = sample(rng, p.mean, p.covariance);
      const double r = log_density_lu(x, p.mean, p.covariance) - log_density_lu(x, q.mean, q.covariance);
      sum += r;
      sum2 += r * r;
    }
    const double mc = sum / kSamples;
    const double se = std::sqrt((sum2 / kSamples - mc * mc) / kSamples);
    const double kl = rb::kl_divergence(p, q);
    std::printf("pair %d: closed form %.6f, Monte Carlo %.6f +- %.6f (1 s.e.)\n", pair, kl, mc, se);
    EXPECT_LT(std::abs(kl - mc), 3.29 * se) << "outside the 99.9% interval";  // 6 pairs, fixed seed
  }
}

TEST(KlGaussian, FiniteNonNegativeOnRandomAndNearSingularInputs) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-12, 2);
  int regularised = 0;
  for (int i = 0; i < 20000; ++i) {
    rb::Gaussian3<double> p{random_vec(rng, 1.0), random_spd(rng, std::pow(10.0, u(rng)))};
    rb::Gaussian3<double> q{random_vec(rng, 1.0), random_spd(rng, std::pow(10.0, u(rng)))};
    if (i % 3 == 0) {  // rank-deficient: v v^T (+ tiny)
      const V3 v = random_vec(rng, 1.0);
      q.covariance = v * v.transpose() + (i % 2 ? 0.0 : 1e-20) * M3::Identity();
    }
    if (i % 5 == 0) p.covariance = M3::Zero();  // degenerate point mass
    rb::KlStatus st;
    const double kl = rb::kl_divergence(p, q, st);
    ASSERT_TRUE(std::isfinite(kl)) << i;
    ASSERT_GE(kl, 0.0) << i;
    ASSERT_TRUE(st == rb::KlStatus::ok || st == rb::KlStatus::regularised) << rb::to_string(st) << " " << i;
    regularised += st == rb::KlStatus::regularised;
  }
  EXPECT_GT(regularised, 5000);
}

TEST(KlGaussian, BadInputGivesStatusAndZero) {
  rb::Gaussian3<double> p, q;
  rb::KlStatus st;
  p.mean(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rb::kl_divergence(p, q, st), 0.0);
  EXPECT_EQ(st, rb::KlStatus::invalid_input);
  p = {};
  q.covariance(2, 2) = -1.0;
  EXPECT_EQ(rb::kl_divergence(p, q, st), 0.0);
  EXPECT_EQ(st, rb::KlStatus::invalid_input);
  q = {};
  q.covariance(0, 1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(rb::kl_divergence(p, q, st), 0.0);
  EXPECT_EQ(st, rb::KlStatus::invalid_input);
  q = {};
  q.covariance << 1, 2, 0, 2, 1, 0, 0, 0, 1;  // indefinite: not PD even after the jitter budget
  EXPECT_EQ(rb::kl_divergence(p, q, st), 0.0);
  EXPECT_EQ(st, rb::KlStatus::numerical);
}

TEST(KlGaussian, AllocationFreeAndBitIdentical) {
  std::mt19937_64 rng(9);
  std::vector<rb::Gaussian3<double>> gs;
  for (int i = 0; i < 64; ++i) gs.push_back({random_vec(rng, 1.0), random_spd(rng, 1e-3)});
  auto run = [&](std::uint64_t& out) {
    retro::test::BitHash h;
    RETRO_EXPECT_NO_ALLOCATION({
      for (std::size_t i = 0; i + 1 < gs.size(); ++i) h.add(rb::kl_divergence(gs[i], gs[i + 1]));
    });
    out = h.value();
  };
  std::uint64_t a = 0, b = 1;
  run(a);
  run(b);
  EXPECT_EQ(a, b);
}

using Mix = rb::GaussianMixture<double, 3, 4>;

double mixture_log_density(const Mix& f, const V3& x) {  // log-sum-exp: no underflow far from g
  double l[4];
  double mx = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < f.count; ++a) {
    const auto i = static_cast<std::size_t>(a);
    l[a] = std::log(f.weights[i]) + log_density_lu(x, f.means[i], f.covariances[i]);
    mx = std::max(mx, l[a]);
  }
  double s = 0.0;
  for (int a = 0; a < f.count; ++a) s += std::exp(l[a] - mx);
  return mx + std::log(s);
}

Mix random_mixture(std::mt19937_64& rng, int count, double spread) {
  Mix f;
  f.count = count;
  std::uniform_real_distribution<double> u(0.2, 1.0);
  double sum = 0.0;
  for (int a = 0; a < count; ++a) {
    const auto i = static_cast<std::size_t>(a);
    f.weights[i] = u(rng);
    sum += f.weights[i];
    f.means[i] = random_vec(rng, spread);
    f.covariances[i] = random_spd(rng, 0.05);
  }
  for (int a = 0; a < count; ++a) f.weights[static_cast<std::size_t>(a)] /= sum;
  return f;
}

TEST(KlMixture, ExactForSingleComponentsAndZeroForEqual) {
  std::mt19937_64 rng(11);
  const Mix f = random_mixture(rng, 1, 1.0), g = random_mixture(rng, 1, 1.0);
  rb::KlStatus st;
  const double v = rb::kl_divergence_variational(f, g, st);
  EXPECT_EQ(st, rb::KlStatus::ok);
  const double exact = rb::kl_divergence<double, 3>(f.means[0], f.covariances[0], g.means[0], g.covariances[0], st);
  EXPECT_NEAR(v, exact, 1e-12);
  const Mix h = random_mixture(rng, 4, 1.0);
  EXPECT_EQ(rb::kl_divergence_variational(h, h, st), 0.0);
  Mix bad = h;
  bad.weights[2] = -0.1;
  EXPECT_EQ(rb::kl_divergence_variational(bad, h, st), 0.0);
  EXPECT_EQ(st, rb::KlStatus::invalid_input);
  bad = h;
  bad.count = 0;
  EXPECT_EQ(rb::kl_divergence_variational(bad, h, st), 0.0);
  EXPECT_EQ(st, rb::KlStatus::invalid_input);
}

std::pair<double, double> mixture_kl_monte_carlo(const Mix& f, const Mix& g, int samples, std::mt19937_64& rng) {
  std::discrete_distribution<int> pick(f.weights.begin(), f.weights.begin() + f.count);
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < samples; ++i) {
    const auto a = static_cast<std::size_t>(pick(rng));
    const V3 x = sample(rng, f.means[a], f.covariances[a]);
    const double r = mixture_log_density(f, x) - mixture_log_density(g, x);
    sum += r;
    sum2 += r * r;
  }
  const double mc = sum / samples;
  return {mc, std::sqrt((sum2 / samples - mc * mc) / samples)};
}

TEST(KlMixture, VariationalApproximationTracksMonteCarloForBeliefUpdates) {
  // The regime RETRO uses: g is an updated f (components moved by a fraction of their spread, variances
  // rescaled, weights shifted). Asserted: within 15% of Monte Carlo (+ 3.3 standard errors); measured
  // deviations are 1% to 12%.
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(0.7, 1.4);
  for (int pair = 0; pair < 6; ++pair) {
    const Mix f = random_mixture(rng, 3, 1.0);
    Mix g = f;
    double wsum = 0.0;
    for (int a = 0; a < 3; ++a) {
      const auto i = static_cast<std::size_t>(a);
      g.means[i] += random_vec(rng, 0.05);
      g.covariances[i] *= u(rng);
      g.weights[i] *= u(rng);
      wsum += g.weights[i];
    }
    for (int a = 0; a < 3; ++a) g.weights[static_cast<std::size_t>(a)] /= wsum;
    const auto [mc, se] = mixture_kl_monte_carlo(f, g, 100000, rng);
    rb::KlStatus st;
    const double v = rb::kl_divergence_variational(f, g, st);
    std::printf("belief-update mixture pair %d: variational %.5f, Monte Carlo %.5f +- %.5f\n", pair, v, mc, se);
    EXPECT_EQ(st, rb::KlStatus::ok);
    EXPECT_LT(std::abs(v - mc), 0.15 * mc + 3.29 * se);
  }
}

TEST(KlMixture, VariationalApproximationExactInTheWellSeparatedLimit) {
  // Far-apart components, g with the same means: KL -> sum pi_a ln(pi_a/w_a) + sum pi_a KL(f_a||g_a).
  std::mt19937_64 rng(29);
  Mix f = random_mixture(rng, 3, 1.0);
  for (int a = 0; a < 3; ++a) f.means[static_cast<std::size_t>(a)] = V3::Unit(a) * 50.0;
  Mix g = f;
  g.weights = {0.5, 0.3, 0.2, 0.0};
  for (int a = 0; a < 3; ++a) g.covariances[static_cast<std::size_t>(a)] *= 1.5 + 0.5 * a;
  double limit = 0.0;
  rb::KlStatus st;
  for (int a = 0; a < 3; ++a) {
    const auto i = static_cast<std::size_t>(a);
    limit += f.weights[i] * (std::log(f.weights[i] / g.weights[i]) +
                             rb::kl_divergence<double, 3>(f.means[i], f.covariances[i], g.means[i], g.covariances[i], st));
  }
  const double v = rb::kl_divergence_variational(f, g, st);
  EXPECT_NEAR(v, limit, 1e-9 * limit);
  const auto [mc, se] = mixture_kl_monte_carlo(f, g, 100000, rng);
  EXPECT_LT(std::abs(v - mc), 3.29 * se);
}

TEST(KlMixture, LargeDivergencesAreOnlyApproximate) {
  // Documented limitation (docs/belief.md): the approximation has no error bound for unrelated mixtures
  // (measured here: within 5%); this test prints the figures and asserts only finiteness and a factor 2.
  std::mt19937_64 rng(13);
  for (int pair = 0; pair < 3; ++pair) {
    const Mix f = random_mixture(rng, 3, 2.0), g = random_mixture(rng, 4, 2.0);
    const auto [mc, se] = mixture_kl_monte_carlo(f, g, 50000, rng);
    rb::KlStatus st;
    const double v = rb::kl_divergence_variational(f, g, st);
    std::printf("unrelated mixture pair %d: variational %.3f, Monte Carlo %.3f +- %.3f\n", pair, v, mc, se);
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_GT(v, 0.5 * mc);
    EXPECT_LT(v, 2.0 * mc);
  }
}

// --- GMM predictor -------------------------------------------------------------------------------

std::vector<double> header(int K) {
  return {rb::kGmmMagic, rb::kGmmVersion, double(K), 6, 3, 1, 0, 0, 0.45, 0, 1, 0, 0, 0, 1};
}
void push_component(std::vector<double>& v, double w, const Eigen::Matrix<double, 9, 1>& mu, const Eigen::Matrix<double, 9, 9>& S) {
  v.push_back(w);
  for (int i = 0; i < 9; ++i) v.push_back(mu(i));
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) v.push_back(S(i, j));
}

Eigen::Matrix<double, 9, 9> random_spd9(std::mt19937_64& rng) {
  std::normal_distribution<double> n01;
  Eigen::Matrix<double, 9, 9> A;
  for (int i = 0; i < 81; ++i) A(i) = n01(rng);
  return A * A.transpose() + 0.5 * Eigen::Matrix<double, 9, 9>::Identity();
}

TEST(GmmPredictor, SingleComponentIsTheConditionalGaussian) {
  std::mt19937_64 rng(17);
  const auto S = random_spd9(rng);
  Eigen::Matrix<double, 9, 1> mu;
  for (int i = 0; i < 9; ++i) mu(i) = 0.1 * i;
  auto v = header(1);
  push_component(v, 1.0, mu, S);
  auto model = std::make_unique<rb::InterceptGmm<double>>();
  ASSERT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::ok);
  Eigen::Matrix<double, 6, 1> x;
  x << 0.3, -0.2, 0.1, 0.5, 0.2, 0.9;
  V3 m;
  M3 C;
  ASSERT_EQ(rb::gmm_regress(*model, x, m, C), rb::GmmStatus::ok);
  const Eigen::Matrix<double, 6, 6> Sxx_inv = S.topLeftCorner<6, 6>().inverse();
  const V3 m_ref = mu.tail<3>() + S.bottomLeftCorner<3, 6>() * Sxx_inv * (x - mu.head<6>());
  const M3 C_ref = S.bottomRightCorner<3, 3>() - S.bottomLeftCorner<3, 6>() * Sxx_inv * S.topRightCorner<6, 3>();
  EXPECT_LT((m - m_ref).norm(), 1e-10);
  EXPECT_LT((C - C_ref).norm(), 1e-10);
}

TEST(GmmPredictor, MixtureResponsibilitiesAndMomentMatching) {
  // Two components with identity covariances: weights of the conditional mixture are the normalised
  // w_k N(x; mu_k, I), and the outputs are independent of x, so E and Cov follow in closed form.
  Eigen::Matrix<double, 9, 1> mu1 = Eigen::Matrix<double, 9, 1>::Zero(), mu2 = mu1;
  mu2.head<6>().setConstant(0.5);
  mu1.tail<3>() << 1, 2, 3;
  mu2.tail<3>() << -1, 0, 1;
  auto v = header(2);
  push_component(v, 0.3, mu1, Eigen::Matrix<double, 9, 9>::Identity());
  push_component(v, 0.7, mu2, Eigen::Matrix<double, 9, 9>::Identity());
  auto model = std::make_unique<rb::InterceptGmm<double>>();
  ASSERT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::ok);
  Eigen::Matrix<double, 6, 1> x;
  x << 0.2, 0.1, 0.0, 0.4, 0.3, 0.2;
  const double l1 = 0.3 * std::exp(-0.5 * x.squaredNorm()), l2 = 0.7 * std::exp(-0.5 * (x - mu2.head<6>()).squaredNorm());
  const double h1 = l1 / (l1 + l2), h2 = 1 - h1;
  const V3 m_ref = h1 * mu1.tail<3>() + h2 * mu2.tail<3>();
  const V3 d = mu1.tail<3>() - mu2.tail<3>();
  const M3 C_ref = M3::Identity() + h1 * h2 * d * d.transpose();
  V3 m;
  M3 C;
  ASSERT_EQ(rb::gmm_regress(*model, x, m, C), rb::GmmStatus::ok);
  EXPECT_LT((m - m_ref).norm(), 1e-12);
  EXPECT_LT((C - C_ref).norm(), 1e-12);
  // Far from every component: still a finite prediction, flagged.
  x.setConstant(50.0);
  EXPECT_EQ(rb::gmm_regress(*model, x, m, C), rb::GmmStatus::out_of_distribution);
  EXPECT_TRUE(retro::all_finite(m) && retro::all_finite(C));
  x(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rb::gmm_regress(*model, x, m, C), rb::GmmStatus::invalid_input);
}

TEST(GmmPredictor, BadParameterArraysAreRejected) {
  auto model = std::make_unique<rb::InterceptGmm<double>>();
  std::mt19937_64 rng(19);
  auto good = header(1);
  push_component(good, 1.0, Eigen::Matrix<double, 9, 1>::Zero(), random_spd9(rng));
  ASSERT_EQ(rb::gmm_load(good.data(), good.size(), *model), rb::GmmStatus::ok);
  auto v = good;
  v.pop_back();
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_size);
  EXPECT_EQ(model->count, 0);
  V3 m;
  M3 C;
  EXPECT_EQ(rb::gmm_regress(*model, Eigen::Matrix<double, 6, 1>::Zero().eval(), m, C), rb::GmmStatus::not_loaded);
  v = good;
  v[0] = 1.0;
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_header);
  v = good;
  v[3] = 5;
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_size);
  v = good;
  v[2] = 13;  // more components than compiled in
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_size);
  v = good;
  v[15] = 0.0;  // weight
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_weight);
  v = good;
  v[15 + 10] = -5.0;  // covariance (0,0) negative
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_covariance);
  v = good;
  v[30] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rb::gmm_load(v.data(), v.size(), *model), rb::GmmStatus::bad_covariance);
  EXPECT_EQ(rb::gmm_load(nullptr, 0, *model), rb::GmmStatus::bad_size);
  EXPECT_EQ(model->count, 0);
}

std::unique_ptr<rb::InterceptGmm<double>> load_default() {
  std::vector<double> v;
  std::string err;
  if (!rt::read_number_file(RETRO_GMM_DEFAULT_FILE, v, err)) {
    ADD_FAILURE() << err;
    return nullptr;
  }
  auto model = std::make_unique<rb::InterceptGmm<double>>();
  const auto st = rb::gmm_load(v.data(), v.size(), *model);
  EXPECT_EQ(st, rb::GmmStatus::ok) << rb::to_string(st);
  return model;
}

TEST(GmmPredictor, DefaultFileLoadsAndInferenceIsAllocationFreeAndBitIdentical) {
  const auto model = load_default();
  ASSERT_TRUE(model);
  EXPECT_EQ(model->count, rb::kInterceptGmmComponents);
  auto run = [&](std::uint64_t& out) {
    retro::test::BitHash h;
    Eigen::Matrix<double, 6, 1> x;
    x << 2.0, 0.1, 1.3, -4.0, 0.0, 1.0;
    V3 m;
    M3 C;
    RETRO_EXPECT_NO_ALLOCATION({
      for (int i = 0; i < 100; ++i) {
        x(0) -= 0.01;
        h.add(rb::gmm_regress(*model, x, m, C));
        h.add(m);
        h.add(C);
      }
    });
    out = h.value();
  };
  std::uint64_t a = 0, b = 1;
  run(a);
  run(b);
  EXPECT_EQ(a, b);
}

TEST(InterceptPrediction, ErrorShrinksWithTimeSinceReleaseTrackerAndGmm) {
  // 300 fresh throws (seed differs from the GMM's training library), camera with 5% dropouts and 1%
  // outliers. At each time since release, predict the crossing of the intercept plane x = 0.45 m by the
  // tracker (predict_crossing) and by the GMM (gmm_predict_intercept); compare with the reference flight.
  const auto gmm = load_default();
  ASSERT_TRUE(gmm);
  rb::BallTrackerModel<double> m;
  rt::FlightParams f;
  f.drag_k = m.ball.drag_k();
  rt::CameraSpec cam;
  cam.dropout_probability = 0.05;
  cam.outlier_probability = 0.01;
  std::mt19937_64 rng(777);
  const double taus[] = {0.05, 0.10, 0.15, 0.20, 0.30, 0.40, 0.50};
  constexpr int kT = 7;
  double err_tr[kT] = {}, err_gm[kT] = {}, terr_tr[kT] = {}, terr_gm[kT] = {}, nees_tr[kT] = {}, nees_gm[kT] = {};
  int n[kT] = {};
  const rb::Plane<double> plane{V3::UnitX(), 0.45};
  for (int r = 0; r < 300; ++r) {
    const auto th = rt::sample_throw(rt::ThrowSpec{}, f, rng);
    double t_cross = 0.0;
    rt::FlightState xc;
    ASSERT_TRUE(rt::flight_crossing(f, th.x0, V3::UnitX(), 0.45, -1, 3.0, t_cross, xc));
    const auto frames = rt::observe_flight(f, th, cam, t_cross, rng);
    rb::BallTrackerData<double> d;
    std::size_t next = 0;
    for (int k = 0; k < kT; ++k) {
      while (next < frames.size() && frames[next].t_s <= taus[k] + 1e-9)
        (void)rb::tracker_update(m, d, {frames[next].t_s, frames[next].position_m, frames[next].valid}), ++next;
      if (d.state != rb::TrackState::tracking || t_cross - d.t_s < 0.02) continue;
      rb::CrossingPrediction<double> ct, cg;
      if (rb::predict_crossing(m, d, plane, rb::CrossingDirection::decreasing, 3.0, 0.01, ct) != rb::PredictionStatus::ok)
        continue;
      const auto gs = rb::gmm_predict_intercept(*gmm, d, cg);
      if (gs != rb::GmmStatus::ok && gs != rb::GmmStatus::out_of_distribution) continue;
      const Eigen::Vector2d et = (ct.point.mean - xc.head<3>()).tail<2>(), eg = (cg.point.mean - xc.head<3>()).tail<2>();
      err_tr[k] += et.norm();
      err_gm[k] += eg.norm();
      terr_tr[k] += std::abs(ct.time_s - t_cross);
      terr_gm[k] += std::abs(cg.time_s - t_cross);
      nees_tr[k] += et.dot(ct.point.covariance.bottomRightCorner<2, 2>().ldlt().solve(et));
      nees_gm[k] += eg.dot(cg.point.covariance.bottomRightCorner<2, 2>().ldlt().solve(eg));
      ++n[k];
    }
  }
  std::printf("\n| time since release (s) | throws | tracker point error (mm) | GMM point error (mm) | tracker time error (ms) "
              "| GMM time error (ms) | tracker NEES (2 dof) | GMM NEES (2 dof) |\n|---|---|---|---|---|---|---|---|\n");
  for (int k = 0; k < kT; ++k) {
    ASSERT_GT(n[k], 250) << "tau " << taus[k];
    for (double* a : {err_tr, err_gm, terr_tr, terr_gm, nees_tr, nees_gm}) a[k] /= n[k];
    std::printf("| %.2f | %d | %.1f | %.1f | %.2f | %.2f | %.2f | %.2f |\n", taus[k], n[k], 1e3 * err_tr[k], 1e3 * err_gm[k],
                1e3 * terr_tr[k], 1e3 * terr_gm[k], nees_tr[k], nees_gm[k]);
  }
  for (int k = 1; k < kT; ++k) EXPECT_LT(err_tr[k], err_tr[k - 1]) << "tracker error must shrink, tau " << taus[k];
  EXPECT_LT(err_gm[kT - 1], 0.5 * err_gm[0]) << "GMM error must shrink";
  EXPECT_LT(err_gm[3], err_gm[0]);
  // Calibration: the tracker's in-plane NEES stays near its expectation 2 once it has data.
  for (int k = 2; k < kT; ++k) EXPECT_LT(nees_tr[k], 4.0) << "tau " << taus[k];
}

}  // namespace
