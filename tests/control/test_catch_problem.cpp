// The catch problem's terminal gradient (position and hand-velocity residuals, closed-form d(J qd)/dq)
// against central differences of its own terminal cost, at random in-limit states. The box terms are
// inactive there (inside the soft box), so the difference quotient checks exactly the residual terms.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

#include "retro/control/catch_problem.hpp"
#include "retro/model/panda.hpp"

namespace {

using namespace retro;

TEST(CatchProblem, TerminalGradientMatchesCentralDifferences) {
  const auto arm = model::make_panda<double>();
  control::CatchProblem<double> p;
  p.model = &arm;
  p.set_limits_from_model();
  p.target_m = Vec3<double>(0.5, 0.1, 0.5);
  p.hand_velocity_m_s = Vec3<double>(-0.6, 0.1, -0.3);
  control::CatchProblem<double>::Data d;
  std::mt19937 g(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Vec<double, 14> x;
    for (int i = 0; i < 7; ++i) {
      x(i) = p.q_lo(i) + (p.q_hi(i) - p.q_lo(i)) * (0.1 + 0.8 * unit(g));
      x(7 + i) = p.qd_soft(i) * (1.6 * unit(g) - 0.8);
    }
    Vec<double, 14> lx;
    Mat<double, 14, 14> lxx;
    const double c = p.terminal_derivatives(d, x, lx, lxx);
    EXPECT_DOUBLE_EQ(c, p.terminal(d, x));
    for (int i = 0; i < 14; ++i) {
      const double h = 1e-6;
      Vec<double, 14> xp = x, xm = x;
      xp(i) += h;
      xm(i) -= h;
      const double fd = (p.terminal(d, xp) - p.terminal(d, xm)) / (2 * h);
      EXPECT_NEAR(lx(i), fd, 1e-5 * (1.0 + std::abs(fd))) << "trial " << trial << " x" << i;
    }
    // The Gauss-Newton Hessian is symmetric positive semi-definite.
    EXPECT_LT((lxx - lxx.transpose()).cwiseAbs().maxCoeff(), 1e-9);
    const Eigen::SelfAdjointEigenSolver<Mat<double, 14, 14>> eig(lxx);
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-6);
  }
}

}  // namespace
