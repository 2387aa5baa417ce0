// Tests of the RETRO adjustment (paper form and sensitivity form) against independent references:
// a dense Newton re-solve of the test problem, a dense LU solve of the paper's partitioned equation,
// the unscented transform (exact for quadratics) for dL, finite differences for the costate recursion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/LU>

#include "adjust_fixture.hpp"
#include "retro/adjust/adjust.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"

namespace {

using namespace retro::adjust;
using namespace retro::adjust::test;
using Adj = Adjustment<double, kNX, kNU, kT>;
using PaperWs = PaperWorkspace<double, kNX, kNU, kT>;
using SensWs = SensitivityWorkspace<double, kNX, kNU, kT>;
using Cache = SensitivityCache<double, kNX, kNU, kT>;

struct Fixture {
  Problem prob;
  Targets o;
  Beliefs prior;
  VecX u;
  std::unique_ptr<NominalT> n = std::make_unique<NominalT>();
  std::unique_ptr<PaperWs> pws = std::make_unique<PaperWs>();
  std::unique_ptr<SensWs> sws = std::make_unique<SensWs>();
  std::unique_ptr<Cache> cache = std::make_unique<Cache>();
  std::unique_ptr<Adj> adj = std::make_unique<Adj>();

  explicit Fixture(double a, double r = 1.0, double w_term = 10.0) {
    prob.a = a;
    prob.r = r;
    prob.w_term = w_term;
    o = ball_path(Eigen::Vector3d(0.5, -0.3, 0.4));
    prior = beliefs_from(o, 0.05);
    u = prob.solve(o, VecX::Zero(3 * kT));
    prob.make_nominal(u, o, *n);
    EXPECT_EQ(prepare_sensitivity(*n, *cache), AdjustStatus::ok);
  }
};

Targets shifted(const Targets& o, const Eigen::Vector3d& d, bool ramp = true) {
  Targets s = o;
  for (int t = 0; t <= kT; ++t) s[t] += ramp ? d * (double(t) / kT) : d;
  return s;
}

double cosine(const VecX& a, const VecX& b) { return a.dot(b) / (a.norm() * b.norm()); }

// ---------------------------------------------------------------------------------------------------------
TEST(AdjustZeroShift, ExactlyZeroForBothForms) {
  for (double a : {0.0, 0.3}) {
    Fixture s(a);
    const Beliefs post = s.prior;
    PaperSettings<double> ps;
    ASSERT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::ok);
    for (int t = 0; t < kT; ++t)
      for (int i = 0; i < kNU; ++i) EXPECT_EQ(s.adj->delta_u[t](i), 0.0);
    for (int t = 0; t <= kT; ++t) {
      EXPECT_EQ(s.pws->log_z[t], 0.0);
      EXPECT_EQ(s.pws->delta_l[t], 0.0);
      EXPECT_EQ(s.adj->delta_x[t].cwiseAbs().maxCoeff(), 0.0);
    }
    ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
              AdjustStatus::ok);
    for (int t = 0; t < kT; ++t) EXPECT_EQ(s.adj->delta_u[t].cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(AdjustSensitivity, ExactForLinearQuadraticAgainstReSolve) {
  Fixture s(0.0);
  const Targets o2 = shifted(s.o, Eigen::Vector3d(0.08, 0.05, -0.06));
  const Beliefs post = beliefs_from(o2, 0.03);
  const VecX u_ref = s.prob.solve(o2, s.u);  // closed form: one Newton step is exact for LQ
  ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
            AdjustStatus::ok);
  const VecX du = stack(s.adj->delta_u);
  const VecX du_ref = u_ref - s.u;
  EXPECT_LT((du - du_ref).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + du_ref.cwiseAbs().maxCoeff()));
  // delta_x is the rollout change too.
  const auto x_ref = s.prob.rollout(u_ref);
  for (int t = 0; t <= kT; ++t)
    EXPECT_LT((s.n->x_bar[t] + s.adj->delta_x[t] - x_ref[t]).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(AdjustSensitivity, ErrorFallsQuadraticallyWithShift) {
  Fixture s(0.3);
  const Eigen::Vector3d dir(0.6, 0.5, -0.4);
  std::array<double, 5> eps{0.2, 0.1, 0.05, 0.025, 0.0125};
  std::array<double, 5> err{};
  for (std::size_t i = 0; i < eps.size(); ++i) {
    const Targets o2 = shifted(s.o, eps[i] * dir);
    const Beliefs post = beliefs_from(o2, 0.05);
    const VecX u_ref = s.prob.solve(o2, s.u);
    ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
              AdjustStatus::ok);
    err[i] = (s.u + stack(s.adj->delta_u) - u_ref).norm();
    // and the first-order change itself is not negligible against the error
    EXPECT_LT(err[i], 0.2 * (u_ref - s.u).norm());
  }
  // least-squares slope of log err against log eps
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < eps.size(); ++i) {
    mx += std::log(eps[i]) / 5.0;
    my += std::log(err[i]) / 5.0;
  }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < eps.size(); ++i) {
    sxy += (std::log(eps[i]) - mx) * (std::log(err[i]) - my);
    sxx += (std::log(eps[i]) - mx) * (std::log(eps[i]) - mx);
  }
  const double slope = sxy / sxx;
  EXPECT_GT(slope, 1.8);
  EXPECT_LT(slope, 2.2);
  std::printf("sensitivity error vs shift: slope %.3f (errors %.3e .. %.3e)\n", slope, err[0], err[4]);
}

TEST(AdjustDirection, BothFormsMoveTowardTheReOptimisedSolution) {
  for (double a : {0.0, 0.3}) {
    Fixture s(a);
    const Targets o2 = shifted(s.o, Eigen::Vector3d(0.05, -0.04, 0.03));
    const Beliefs post = beliefs_from(o2, 0.04);
    const VecX u_ref = s.prob.solve(o2, s.u);
    const VecX d_ref = u_ref - s.u;
    const double j_nominal = s.prob.cost(s.u, o2);
    for (ControlMetric m : {ControlMetric::cost_hessian, ControlMetric::q_uu}) {
      PaperSettings<double> ps;
      ps.metric = m;
      ASSERT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::ok);
      const VecX du = stack(s.adj->delta_u);
      std::printf("paper a=%.1f metric=%d cosine=%.4f cost nominal=%.6f adjusted=%.6f reopt=%.6f |du|/|d_ref|=%.3f\n", a,
                  int(m), cosine(du, d_ref), j_nominal, s.prob.cost(s.u + du, o2), s.prob.cost(u_ref, o2),
                  du.norm() / d_ref.norm());
      EXPECT_GT(cosine(du, d_ref), 0.0) << "a=" << a << " metric=" << int(m);
      EXPECT_LT(s.prob.cost(s.u + du, o2), j_nominal) << "a=" << a << " metric=" << int(m);
    }
    ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
              AdjustStatus::ok);
    const VecX du = stack(s.adj->delta_u);
    std::printf("sensitivity a=%.1f cosine=%.6f cost adjusted=%.6f\n", a, cosine(du, d_ref), s.prob.cost(s.u + du, o2));
    EXPECT_GT(cosine(du, d_ref), 0.99);
    EXPECT_LT(s.prob.cost(s.u + du, o2), j_nominal);
  }
}

// ---------------------------------------------------------------------------------------------------------
// The O(T) suffix-sum solve equals the paper's partitioned equation solved by dense LU.
void expect_matches_dense_lu(const PaperWs& ws, double eta) {
  constexpr int N = kT;  // non-terminal knots 0..T-1
  Eigen::Matrix<double, N, N> m = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, 1> rhs;
  const double z_terminal = std::exp(-ws.delta_l[kT] / eta);
  for (int t = 0; t < N; ++t) {
    double s = 0;
    for (int j = t; j <= kT; ++j) s += ws.passive[j];
    for (int j = t; j < N; ++j) m(t, j) = -ws.passive[j] / s;  // -P_NN
    m(t, t) += std::exp(ws.delta_l[t] / eta);                  // diag(e^{dL_N/eta})
    rhs(t) = ws.passive[kT] / s * z_terminal;                   // P_NT z_T
  }
  const Eigen::Matrix<double, N, 1> z = Eigen::PartialPivLU<Eigen::Matrix<double, N, N>>(m).solve(rhs);
  for (int t = 0; t < N; ++t) EXPECT_NEAR(std::exp(ws.log_z[t]) / z(t), 1.0, 1e-12) << "t=" << t;
}

TEST(AdjustDesirability, SuffixSumSolveEqualsDenseLU) {
  Fixture s(0.3);
  // A belief shift with moving means and changing covariances (dL of both signs).
  Beliefs post = beliefs_from(shifted(s.o, Eigen::Vector3d(0.1, -0.07, 0.05)), 0.02);
  for (int t = 0; t <= kT; ++t) post[t].covariance(0, 1) = post[t].covariance(1, 0) = 1e-4 * std::sin(t);
  for (double eta : {0.05, 1.0, 20.0}) {
    PaperSettings<double> ps;
    ps.eta = eta;
    ASSERT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::ok);
    expect_matches_dense_lu(*s.pws, eta);
  }
  // Hand-made dL and p (with the terminal z far from 1) through solve_desirability directly.
  for (int t = 0; t <= kT; ++t) {
    s.pws->delta_l[t] = 0.3 * std::sin(1.7 * t) + (t == kT ? 2.0 : 0.0);
    s.pws->passive[t] = 0.05 + 0.9 * std::abs(std::cos(0.9 * t));
    s.pws->dL_dx[t].setZero();
  }
  ASSERT_EQ(solve_desirability(*s.n, 0.7, *s.pws), AdjustStatus::ok);
  expect_matches_dense_lu(*s.pws, 0.7);
}

TEST(AdjustDesirability, NoShiftGivesZOneAndDivergenceIsReported) {
  Fixture s(0.0);
  for (int t = 0; t <= kT; ++t) {
    s.pws->delta_l[t] = 0.0;
    s.pws->passive[t] = 1.0;
    s.pws->dL_dx[t].setZero();
  }
  ASSERT_EQ(solve_desirability(*s.n, 1.0, *s.pws), AdjustStatus::ok);
  for (int t = 0; t <= kT; ++t) EXPECT_EQ(s.pws->log_z[t], 0.0);
  // e^{dL/eta} S_t <= p_t: the first-exit series diverges.
  s.pws->delta_l[kT - 1] = -50.0;
  EXPECT_EQ(solve_desirability(*s.n, 1.0, *s.pws), AdjustStatus::desirability_diverged);
  for (int t = 0; t <= kT; ++t) EXPECT_EQ(s.pws->log_z[t], 0.0);
}

// The costate recursion equals the derivative of dV_t with respect to a perturbation of x_t carried
// forward through the linearised dynamics (finite differences of the whole z solve).
TEST(AdjustDesirability, CostateRecursionMatchesFiniteDifferences) {
  Fixture s(0.3);
  const Beliefs post = beliefs_from(shifted(s.o, Eigen::Vector3d(0.1, -0.07, 0.05)), 0.03);
  PaperSettings<double> ps;
  ps.eta = 0.5;
  ASSERT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::ok);
  const PaperWs base = *s.pws;
  for (int t0 : {0, 7, kT - 1}) {
    for (int k = 0; k < kNX; ++k) {
      const double h = 1e-6;
      double dv[2];
      for (int sgn = 0; sgn < 2; ++sgn) {
        NominalT pert = *s.n;
        Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
        dx(k) = sgn == 0 ? h : -h;
        for (int j = t0; j <= kT; ++j) {
          pert.task_point[j] += s.n->task_jacobian[j] * dx;  // first-order task-point change
          if (j < kT) dx = s.n->f_x[j] * dx;
        }
        auto ws = std::make_unique<PaperWs>();
        ASSERT_EQ(paper_adjust(pert, s.prior, post, ps, *ws, *s.adj), AdjustStatus::ok);
        dv[sgn] = ws->delta_v[t0];
      }
      const double fd = (dv[0] - dv[1]) / (2 * h);
      EXPECT_NEAR(base.dV_dx[t0](k), fd, 1e-6 * (1.0 + std::abs(fd))) << "t=" << t0 << " k=" << k;
    }
  }
}

// ---------------------------------------------------------------------------------------------------------
TEST(AdjustBeliefTerms, ExpectedCostChangeMatchesUnscentedTransform) {
  // E over N(mu, S) of a quadratic: the unscented transform with kappa = 0 and 2n sigma points is exact.
  auto expect_ut = [](const Eigen::Vector3d& p, const Eigen::Matrix3d& w, const retro::belief::Gaussian3<double>& g) {
    const Eigen::Matrix3d l = g.covariance.llt().matrixL();
    double e = 0;
    for (int i = 0; i < 3; ++i)
      for (double sg : {-1.0, 1.0}) {
        const Eigen::Vector3d o = g.mean + sg * std::sqrt(3.0) * l.col(i);
        e += 0.5 * (p - o).dot(w * (p - o)) / 6.0;
      }
    return e;
  };
  retro::belief::Gaussian3<double> a, b;
  a.mean = {0.3, -0.2, 0.5};
  a.covariance << 0.04, 0.01, 0.0, 0.01, 0.03, -0.005, 0.0, -0.005, 0.02;
  b.mean = {0.35, -0.1, 0.45};
  b.covariance << 0.01, 0.002, 0.001, 0.002, 0.02, 0.0, 0.001, 0.0, 0.015;
  Eigen::Matrix3d w;
  w << 5, 1, 0, 1, 3, 0.5, 0, 0.5, 2;
  const Eigen::Vector3d p(0.4, 0.0, 0.3);
  EXPECT_NEAR(expected_cost_change(p, w, a, b), expect_ut(p, w, b) - expect_ut(p, w, a), 1e-14);
}

TEST(AdjustBeliefTerms, DetectShiftKlAndThreshold) {
  // Diagonal covariances: the KL is the sum of the paper's 1-D Gaussian formula (Appendix B, Theorem).
  Beliefs prior, post;
  for (int t = 0; t <= kT; ++t) {
    prior[t].mean = {0.1 * t, 0.0, 1.0};
    prior[t].covariance = Eigen::Vector3d(0.04, 0.09, 0.01).asDiagonal();
    post[t].mean = prior[t].mean + Eigen::Vector3d(0.01 * t, -0.02, 0.0);
    post[t].covariance = Eigen::Vector3d(0.02, 0.09, 0.005).asDiagonal();
  }
  std::array<double, kT + 1> kl{};
  const auto r = detect_shift<double, kT>(prior, post, 0.5, kl);
  ASSERT_EQ(r.status, AdjustStatus::ok);
  double mx = 0;
  for (int t = 0; t <= kT; ++t) {
    double ref = 0;
    for (int i = 0; i < 3; ++i) {
      const double s1 = std::sqrt(post[t].covariance(i, i)), s2 = std::sqrt(prior[t].covariance(i, i));
      const double dm = post[t].mean(i) - prior[t].mean(i);
      ref += std::log(s2 / s1) + (s1 * s1 + dm * dm) / (2 * s2 * s2) - 0.5;
    }
    EXPECT_NEAR(kl[t], ref, 1e-12);
    mx = std::max(mx, ref);
  }
  EXPECT_NEAR(r.max_kl, mx, 1e-12);
  EXPECT_EQ(r.argmax, kT);
  EXPECT_EQ(r.triggered, mx > 0.5);
  const auto r2 = detect_shift<double, kT>(prior, post, 1e9, kl);
  EXPECT_FALSE(r2.triggered);
  post[3].covariance(0, 0) = -1.0;
  const auto r3 = detect_shift<double, kT>(prior, post, 0.5, kl);
  EXPECT_EQ(r3.status, AdjustStatus::covariance_not_positive);
  EXPECT_FALSE(r3.triggered);
}

// ---------------------------------------------------------------------------------------------------------
TEST(AdjustCommit, PosteriorBecomesPriorAndPlanBecomesNominal) {
  Fixture s(0.0);
  const Targets o2 = shifted(s.o, Eigen::Vector3d(0.06, 0.02, -0.03));
  const Beliefs post = beliefs_from(o2, 0.03);
  const Targets o_half = shifted(s.o, Eigen::Vector3d(0.03, 0.01, -0.015));
  const Beliefs post_half = beliefs_from(o_half, 0.04);
  // Two sensitivity adjustments committed in sequence equal one re-solve (LQ: exact, linear).
  ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post_half, *s.sws, *s.adj),
            AdjustStatus::ok);
  ASSERT_EQ(commit_adjustment(*s.n, s.prior, post_half, *s.adj), AdjustStatus::ok);
  EXPECT_EQ(commit_adjustment(*s.n, s.prior, post_half, *s.adj),
            AdjustStatus::adjustment_not_ok);  // already committed
  for (int t = 0; t <= kT; ++t) EXPECT_EQ(s.prior[t].mean, post_half[t].mean);
  ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
            AdjustStatus::ok);
  ASSERT_EQ(commit_adjustment(*s.n, s.prior, post, *s.adj), AdjustStatus::ok);
  const VecX u_ref = s.prob.solve(o2, s.u);
  for (int t = 0; t < kT; ++t) EXPECT_LT((s.n->u_bar[t] - u_ref.segment<3>(3 * t)).cwiseAbs().maxCoeff(), 1e-10);
  const auto x_ref = s.prob.rollout(u_ref);
  for (int t = 0; t <= kT; ++t) {
    EXPECT_LT((s.n->x_bar[t] - x_ref[t]).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_LT((s.n->task_point[t] - s.prob.h(x_ref[t])).cwiseAbs().maxCoeff(), 1e-10);
  }
  // Now prior == posterior: the next adjustment is exactly zero.
  PaperSettings<double> ps;
  ASSERT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::ok);
  for (int t = 0; t < kT; ++t) EXPECT_EQ(s.adj->delta_u[t].cwiseAbs().maxCoeff(), 0.0);
}

TEST(AdjustFailures, BadInputsGiveStatusAndZeroAdjustment) {
  Fixture s(0.3);
  Beliefs post = beliefs_from(shifted(s.o, Eigen::Vector3d(0.05, 0.0, 0.0)), 0.03);
  PaperSettings<double> ps;
  auto expect_zero = [&](const Adj& a) {
    for (int t = 0; t < kT; ++t) EXPECT_EQ(a.delta_u[t].cwiseAbs().maxCoeff(), 0.0);
    for (int t = 0; t <= kT; ++t) EXPECT_EQ(a.delta_x[t].cwiseAbs().maxCoeff(), 0.0);
  };
  ps.eta = 0.0;
  EXPECT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::invalid_settings);
  expect_zero(*s.adj);
  ps.eta = 1.0;
  ps.p_min = 2.0;
  EXPECT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::invalid_settings);
  ps.p_min = 1e-6;
  Beliefs bad = post;
  bad[4].mean(1) = std::nan("");
  EXPECT_EQ(paper_adjust(*s.n, s.prior, bad, ps, *s.pws, *s.adj), AdjustStatus::invalid_input);
  expect_zero(*s.adj);
  EXPECT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, bad, *s.sws, *s.adj),
            AdjustStatus::invalid_input);
  expect_zero(*s.adj);
  EXPECT_EQ(commit_adjustment(*s.n, s.prior, bad, *s.adj), AdjustStatus::adjustment_not_ok);
  bad = post;
  bad[2].covariance(2, 2) = 0.0;
  EXPECT_EQ(paper_adjust(*s.n, s.prior, bad, ps, *s.pws, *s.adj),
            AdjustStatus::covariance_not_positive);
  expect_zero(*s.adj);
  s.n->l_uu[3](0, 0) = -1.0;
  EXPECT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj),
            AdjustStatus::control_metric_not_positive);
  expect_zero(*s.adj);
  s.n->l_uu[3](0, 0) = 1.0;
  s.n->f_x[5](0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::invalid_input);
  s.n->f_x[5](0, 0) = 1.0;
  ++s.n->linearisation_revision;  // the cache no longer matches
  EXPECT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
            AdjustStatus::not_prepared);
  expect_zero(*s.adj);
  s.n->Q_uu[2] = -s.n->Q_uu[2];
  EXPECT_EQ(prepare_sensitivity(*s.n, *s.cache), AdjustStatus::control_metric_not_positive);
  EXPECT_FALSE(s.cache->valid);
}

TEST(AdjustClamped, ClampedControlsAreNotAdjusted) {
  Fixture s(0.0);
  for (int t = 0; t < 5; ++t) s.n->u_free[t](1) = 0.0;
  ++s.n->linearisation_revision;
  ASSERT_EQ(prepare_sensitivity(*s.n, *s.cache), AdjustStatus::ok);
  const Beliefs post = beliefs_from(shifted(s.o, Eigen::Vector3d(0.05, 0.05, 0.05)), 0.05);
  PaperSettings<double> ps;
  ASSERT_EQ(paper_adjust(*s.n, s.prior, post, ps, *s.pws, *s.adj), AdjustStatus::ok);
  for (int t = 0; t < 5; ++t) EXPECT_EQ(s.adj->delta_u[t](1), 0.0);
  EXPECT_NE(s.adj->delta_u[0](0), 0.0);
  ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj),
            AdjustStatus::ok);
  for (int t = 0; t < 5; ++t) EXPECT_EQ(s.sws->dk[t](1), 0.0);
}

// The cache folds the backward sweep into two matrices per step (sensitivity_form.hpp). Reference: the
// sweep as the header states it, unfolded, with dynamic-size Eigen and an LU solve on the free controls
// only, on a nominal with clamped controls and a feedback gain K that is non-zero in their rows (the
// case the folding P K must get right).
TEST(AdjustSensitivity, FoldedCacheEqualsTheUnfoldedSweepWithClampedControls) {
  Fixture s(0.3);
  std::mt19937 g(5);
  std::normal_distribution<double> n01;
  for (int t = 0; t < kT; ++t) {
    for (int i = 0; i < kNU; ++i)
      for (int j = 0; j < kNX; ++j) s.n->K[t](i, j) = 0.2 * n01(g);
    if (t % 3 == 0) s.n->u_free[t](t % kNU) = 0.0;
  }
  s.n->u_free[1].setZero();  // a step with every control clamped
  ++s.n->linearisation_revision;
  ASSERT_EQ(prepare_sensitivity(*s.n, *s.cache), AdjustStatus::ok);
  const Beliefs post = beliefs_from(shifted(s.o, Eigen::Vector3d(0.04, -0.03, 0.02)), 0.05);
  ASSERT_EQ(sensitivity_adjust(*s.n, *s.cache, s.prior, post, *s.sws, *s.adj), AdjustStatus::ok);
  const NominalT& n = *s.n;
  std::vector<Eigen::VectorXd> v(kT + 1), dk(kT);
  const auto d = [&](int t) { return Eigen::Vector3d(post[t].mean - s.prior[t].mean); };
  v[kT] = -(Eigen::MatrixXd(n.task_jacobian[kT]).transpose() * (Eigen::MatrixXd(n.target_weight[kT]) * d(kT)));
  for (int t = kT - 1; t >= 0; --t) {
    const Eigen::MatrixXd fx = n.f_x[t], fu = n.f_u[t], K = n.K[t], quu = n.Q_uu[t];
    const Eigen::VectorXd dqx = fx.transpose() * v[t + 1] -
                                Eigen::MatrixXd(n.task_jacobian[t]).transpose() * (Eigen::MatrixXd(n.target_weight[t]) * d(t));
    Eigen::VectorXd dqu = fu.transpose() * v[t + 1];
    std::vector<int> free;
    for (int i = 0; i < kNU; ++i)
      if (n.u_free[t](i) != 0.0) free.push_back(i);
    dk[t] = Eigen::VectorXd::Zero(kNU);
    if (!free.empty()) {
      const int m = static_cast<int>(free.size());
      Eigen::MatrixXd a(m, m);
      Eigen::VectorXd b(m);
      for (int i = 0; i < m; ++i) {
        b(i) = dqu(free[i]);
        for (int j = 0; j < m; ++j) a(i, j) = quu(free[i], free[j]);
      }
      const Eigen::VectorXd x = a.fullPivLu().solve(b);
      for (int i = 0; i < m; ++i) dk[t](free[i]) = -x(i);
    }
    for (int i = 0; i < kNU; ++i)
      if (n.u_free[t](i) == 0.0) dqu(i) = 0.0;
    v[t] = dqx + K.transpose() * dqu;
  }
  Eigen::VectorXd dx = Eigen::VectorXd::Zero(kNX);
  double scale = 0.0, err = 0.0;
  for (int t = 0; t < kT; ++t) {
    const Eigen::VectorXd du = dk[t] + Eigen::MatrixXd(n.K[t]) * dx;
    dx = Eigen::MatrixXd(n.f_x[t]) * dx + Eigen::MatrixXd(n.f_u[t]) * du;
    scale = std::max(scale, du.cwiseAbs().maxCoeff());
    err = std::max(err, (Eigen::VectorXd(s.adj->delta_u[t]) - du).cwiseAbs().maxCoeff());
    err = std::max(err, (Eigen::VectorXd(s.adj->delta_x[t + 1]) - dx).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(scale, 1e-4);
  EXPECT_LT(err, 1e-12 * scale);
  for (int i = 0; i < kNU; ++i) EXPECT_EQ(s.sws->dk[1](i), 0.0);
}

// ---------------------------------------------------------------------------------------------------------
TEST(AdjustHotPath, AllocationFreeAndBitIdentical) {
  Fixture s(0.3);
  const Beliefs post = beliefs_from(shifted(s.o, Eigen::Vector3d(0.05, -0.02, 0.03)), 0.03);
  PaperSettings<double> ps;
  std::array<double, kT + 1> kl{};
  auto run = [&](PaperWs& pws, SensWs& sws, Adj& pa, Adj& sa, std::uint64_t& out) -> void {
    RETRO_EXPECT_NO_ALLOCATION({
      (void)detect_shift<double, kT>(s.prior, post, 0.1, kl);
      (void)paper_adjust(*s.n, s.prior, post, ps, pws, pa);
      (void)sensitivity_adjust(*s.n, *s.cache, s.prior, post, sws, sa);
    });
    retro::test::BitHash h;
    for (int t = 0; t < kT; ++t) {
      h.add(pa.delta_u[t]);
      h.add(sa.delta_u[t]);
    }
    for (int t = 0; t <= kT; ++t) h.add(pws.log_z[t]);
    out = h.value();
  };
  auto p1 = std::make_unique<PaperWs>(), p2 = std::make_unique<PaperWs>();
  auto s1 = std::make_unique<SensWs>(), s2 = std::make_unique<SensWs>();
  auto a1 = std::make_unique<Adj>(), a2 = std::make_unique<Adj>(), b1 = std::make_unique<Adj>(),
       b2 = std::make_unique<Adj>();
  std::uint64_t h1 = 0, h2 = 1;
  run(*p1, *s1, *a1, *b1, h1);
  run(*p2, *s2, *a2, *b2, h2);
  EXPECT_EQ(h1, h2);
  EXPECT_EQ(a1->status, AdjustStatus::ok);
  EXPECT_EQ(b1->status, AdjustStatus::ok);
  NominalT& n = *s.n;
  Beliefs prior = s.prior;
  RETRO_EXPECT_NO_ALLOCATION((void)commit_adjustment(n, prior, post, *a1));
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// Re-timing. A single integrator x' = x + dt u (the paper form's joint part) with velocity controls.
namespace {
using Nom3 = Nominal<double, 3, 3, kT>;

std::unique_ptr<Nom3> integrator_plan(double dt, bool constant) {
  auto n = std::make_unique<Nom3>();
  n->t0_s = 0.4;
  n->dt_s = dt;
  n->x_bar[0] = Eigen::Vector3d(0.1, -0.2, 0.3);
  for (int t = 0; t < kT; ++t) {
    n->u_bar[t] = constant ? Eigen::Vector3d(0.5, -0.25, 1.0)
                           : Eigen::Vector3d(std::sin(0.2 * t), std::cos(0.15 * t), 0.5 + 0.02 * t);
    n->x_bar[t + 1] = n->x_bar[t] + dt * n->u_bar[t];
    n->f_x[t].setIdentity();
    n->f_u[t] = dt * Eigen::Matrix3d::Identity();
    n->K[t] = -Eigen::Matrix3d::Identity();
    n->Q_uu[t] = 2.0 * dt * Eigen::Matrix3d::Identity();
    n->l_uu[t] = dt * Eigen::Matrix3d::Identity();
    n->u_free[t].setOnes();
  }
  for (int t = 0; t <= kT; ++t) {
    n->task_point[t] = n->x_bar[t];
    n->task_jacobian[t].setIdentity();
    n->target_weight[t] = (t == kT ? 10.0 : 0.0) * Eigen::Matrix3d::Identity();
  }
  return n;
}

Eigen::Vector3d integrate_end(const Nom3& n) {
  Eigen::Vector3d x = n.x_bar[0];
  for (int t = 0; t < kT; ++t) x += n.dt_s * n.u_bar[t];
  return x;
}
}  // namespace

TEST(AdjustRetime, IdentityWhenTheInterceptTimeDoesNotMove) {
  auto in = integrator_plan(0.02, false);
  auto out = std::make_unique<Nom3>();
  const auto rep = retime_plan(*in, in->t0_s, in->t0_s + kT * in->dt_s, RetimeMode::preserve_path,
                               Eigen::Vector3d::Zero().eval(), *out);
  ASSERT_EQ(rep.status, AdjustStatus::ok);
  EXPECT_NEAR(rep.sigma, 1.0, 1e-12);
  EXPECT_NEAR(out->dt_s, in->dt_s, 1e-15);
  for (int t = 0; t <= kT; ++t) EXPECT_LT((out->x_bar[t] - in->x_bar[t]).norm(), 1e-12);
  for (int t = 0; t < kT; ++t) {
    EXPECT_LT((out->u_bar[t] - in->u_bar[t]).norm(), 1e-12);
    EXPECT_LT((out->f_u[t] - in->f_u[t]).norm(), 1e-12);
  }
  EXPECT_EQ(out->linearisation_revision, in->linearisation_revision + 1u);
}

TEST(AdjustRetime, PreservesThePathOnTheNewTimeGrid) {
  for (bool constant : {true, false}) {
    for (double delay_s : {0.15, -0.1}) {  // intercept later (stretch) and earlier (compress)
      auto in = integrator_plan(0.02, constant);
      auto out = std::make_unique<Nom3>();
      const double now = in->t0_s + 5 * in->dt_s;
      const double old_end = in->t0_s + kT * in->dt_s;
      const auto rep = retime_plan(*in, now, old_end + delay_s, RetimeMode::preserve_path,
                                   Eigen::Vector3d::Zero().eval(), *out);
      ASSERT_EQ(rep.status, AdjustStatus::ok);
      EXPECT_NEAR(rep.dt_s, (old_end + delay_s - now) / kT, 1e-15);
      EXPECT_NEAR(rep.sigma, (old_end - now) / (old_end + delay_s - now), 1e-14);
      EXPECT_NEAR(out->t0_s, now, 1e-15);
      EXPECT_LT((out->x_bar[0] - in->x_bar[5]).norm(), 1e-12);   // starts where the plan is now
      EXPECT_LT((out->x_bar[kT] - in->x_bar[kT]).norm(), 1e-12);  // ends at the same catch pose
      // Executing the new controls on the new grid reaches the same end point (exact for constant
      // controls; within the resampling error otherwise).
      const Eigen::Vector3d end = integrate_end(*out);
      EXPECT_LT((end - in->x_bar[kT]).norm(), constant ? 1e-12 : 2e-3) << "delay " << delay_s;
      // the linearisation follows dt: f_u = dt' I
      EXPECT_LT((out->f_u[3] - rep.dt_s * Eigen::Matrix3d::Identity()).norm(), 1e-14);
    }
  }
}

TEST(AdjustRetime, PreserveControlsAndBadInput) {
  auto in = integrator_plan(0.02, true);
  auto out = std::make_unique<Nom3>();
  const double old_end = in->t0_s + kT * in->dt_s;
  auto rep = retime_plan(*in, in->t0_s, old_end + 0.2, RetimeMode::preserve_controls,
                         Eigen::Vector3d::Zero().eval(), *out);
  ASSERT_EQ(rep.status, AdjustStatus::ok);
  for (int t = 0; t < kT; ++t) EXPECT_LT((out->u_bar[t] - in->u_bar[t]).norm(), 1e-15);
  const Nom3 before = *out;
  const Eigen::Vector3d mask = Eigen::Vector3d::Zero();
  EXPECT_EQ(retime_plan(*in, in->t0_s + 0.1, in->t0_s + 0.1, RetimeMode::preserve_path, mask, *out).status,
            AdjustStatus::invalid_input);
  EXPECT_EQ(retime_plan(*in, old_end, old_end + 1.0, RetimeMode::preserve_path, mask, *out).status,
            AdjustStatus::invalid_input);
  EXPECT_EQ(retime_plan(*in, std::nan(""), old_end, RetimeMode::preserve_path, mask, *out).status,
            AdjustStatus::invalid_input);
  EXPECT_EQ(retime_plan(*out, out->t0_s, old_end, RetimeMode::preserve_path, mask, *out).status,
            AdjustStatus::aliasing);
  for (int t = 0; t < kT; ++t) EXPECT_EQ(out->u_bar[t], before.u_bar[t]);
  EXPECT_EQ(out->dt_s, before.dt_s);
  RETRO_EXPECT_NO_ALLOCATION(
      (void)retime_plan(*in, in->t0_s + 0.05, old_end - 0.05, RetimeMode::preserve_path, mask, *out));
}

// ---------------------------------------------------------------------------------------------------------
// The adapter from the DDP solver: an LQ problem solved by retro::ddp, adjusted by the sensitivity form,
// equals the DDP re-solve for the shifted target.
#include "retro/adjust/ddp_adapter.hpp"
#include "retro/ddp/lq_problem.hpp"
#include "retro/ddp/solver.hpp"

namespace {
using Lq = retro::ddp::LqProblem<double, kNX, kNU, kT>;

void fill_lq(const Problem& p, const Targets& o, Lq& lq) {
  Eigen::Matrix<double, 3, 6> c = Eigen::Matrix<double, 3, 6>::Zero();
  c.block<3, 3>(0, 0).setIdentity();
  for (int t = 0; t <= kT; ++t) {
    const auto i = static_cast<std::size_t>(t);
    lq.Q[i] = c.transpose() * p.weight(t) * c;
    lq.q[i] = -(c.transpose() * (p.weight(t) * o[i]));
    if (t < kT) {
      lq.A[i] = p.A;
      lq.B[i] = p.B;
      lq.c[i].setZero();
      lq.R[i] = p.r * Eigen::Matrix3d::Identity();
      lq.S_ux[i].setZero();
      lq.r[i].setZero();
    }
  }
}
}  // namespace

TEST(AdjustDdpAdapter, SensitivityOnDdpSolutionEqualsDdpReSolve) {
  Problem p;
  const Targets o = ball_path(Eigen::Vector3d(0.5, -0.3, 0.4));
  const Targets o2 = shifted(o, Eigen::Vector3d(0.04, 0.03, -0.05));
  auto lq = std::make_unique<Lq>();
  auto solver = std::make_unique<retro::ddp::Solver<Lq, kT>>();
  fill_lq(p, o, *lq);
  retro::ddp::cold_start(solver->solution, Eigen::Vector3d::Zero().eval());
  const auto st = solver->solve(*lq, p.x0);
  ASSERT_TRUE(retro::ddp::has_plan(st)) << retro::ddp::to_string(st);
  auto n = std::make_unique<NominalT>();
  Lq::Data data;
  DdpAdapterScratch<Lq> scratch;
  ASSERT_EQ(nominal_from_ddp(*lq, data, scratch, solver->solution, 0.0, p.dt, *n), AdjustStatus::ok);
  for (int t = 0; t <= kT; ++t) {
    n->task_point[t] = n->x_bar[t].head<3>();
    n->task_jacobian[t].setZero();
    n->task_jacobian[t].block<3, 3>(0, 0).setIdentity();
    n->target_weight[t] = p.weight(t);
  }
  auto cache = std::make_unique<Cache>();
  ASSERT_EQ(prepare_sensitivity(*n, *cache), AdjustStatus::ok);
  auto ws = std::make_unique<SensWs>();
  auto adj = std::make_unique<Adj>();
  const Beliefs prior = beliefs_from(o, 0.05), post = beliefs_from(o2, 0.05);
  ASSERT_EQ(sensitivity_adjust(*n, *cache, prior, post, *ws, *adj), AdjustStatus::ok);
  const std::array<Eigen::Vector3d, kT> u_old = solver->solution.u_bar;
  fill_lq(p, o2, *lq);
  const auto st2 = solver->solve(*lq, p.x0);  // warm: the previous plan is the initial guess
  ASSERT_TRUE(retro::ddp::has_plan(st2));
  double err = 0, size = 0;
  for (int t = 0; t < kT; ++t) {
    err = std::max(err, (u_old[t] + adj->delta_u[t] - solver->solution.u_bar[t]).cwiseAbs().maxCoeff());
    size = std::max(size, (solver->solution.u_bar[t] - u_old[t]).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(size, 1e-3);
  EXPECT_LT(err, 1e-8 * (1.0 + size));
  // Zero shift through the adapter is exactly zero in the paper form too.
  PaperSettings<double> ps;
  auto pws = std::make_unique<PaperWs>();
  ASSERT_EQ(paper_adjust(*n, prior, prior, ps, *pws, *adj), AdjustStatus::ok);
  for (int t = 0; t < kT; ++t) EXPECT_EQ(adj->delta_u[t].cwiseAbs().maxCoeff(), 0.0);
  // A stopping tolerance below rounding drives the DDP's regularisation up: reported.
  solver->settings.stop_expected_reduction = 1e-30;
  fill_lq(p, o, *lq);
  (void)solver->solve(*lq, p.x0);
  if (solver->solution.regularisation > kMaxExactRegularisation) {
    EXPECT_EQ(nominal_from_ddp(*lq, data, scratch, solver->solution, 0.0, p.dt, *n), AdjustStatus::ddp_regularised);
  }
  retro::ddp::Solution<Lq, kT> empty;
  EXPECT_EQ(nominal_from_ddp(*lq, data, scratch, empty, 0.0, p.dt, *n), AdjustStatus::invalid_input);
}
