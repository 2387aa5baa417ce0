// The generic DDP solver on linear-quadratic problems, against closed forms: the discrete-time
// Riccati recursion (gains, value function), the condensed KKT system (optimal controls), active-set
// enumeration (box QP) and the projected-gradient optimality conditions (control-limited LQ).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <limits>
#include <memory>
#include <random>

#include "retro/ddp/box_qp.hpp"
#include "retro/ddp/kernels.hpp"
#include "retro/ddp/lq_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"

namespace {
using namespace retro;
using namespace retro::ddp;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int kNx = 4;
constexpr int kNu = 2;
constexpr int kT = 12;
using Lq = LqProblem<double, kNx, kNu, kT>;

// Wrong problem types must be rejected by the concept (a clear compile-time diagnostic).
struct NotAProblem {};
struct MissingTerminal {
  using Scalar = double;
  static constexpr int NX = 2;
  static constexpr int NU = 1;
  struct Data {};
  double running(Data&, const Vec<double, 2>&, const Vec<double, 1>&, int, Vec<double, 2>&) const;
  double running_derivatives(Data&, const Vec<double, 2>&, const Vec<double, 1>&, int,
                             RunningDerivatives<double, 2, 1>&) const;
  void control_bounds(int, Vec<double, 1>&, Vec<double, 1>&) const;
};
static_assert(Problem<Lq>);
static_assert(!Problem<NotAProblem>);
static_assert(!Problem<MissingTerminal>);
static_assert(HasDynamicsAndRunningCost<MissingTerminal> && !HasTerminalCost<MissingTerminal>);

MatrixXd random_matrix(std::mt19937& g, int r, int c) {
  std::normal_distribution<double> n(0.0, 1.0);
  MatrixXd m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = n(g);
  return m;
}

std::unique_ptr<Lq> make_lq(unsigned seed) {
  std::mt19937 g(seed);
  auto p = std::make_unique<Lq>();
  for (int t = 0; t < kT; ++t) {
    const auto i = static_cast<std::size_t>(t);
    p->A[i] = MatrixXd::Identity(kNx, kNx) + 0.2 * random_matrix(g, kNx, kNx);
    p->B[i] = random_matrix(g, kNx, kNu);
    p->c[i] = 0.1 * random_matrix(g, kNx, 1);
    const MatrixXd L = random_matrix(g, kNx, kNx);
    p->Q[i] = L * L.transpose() * 0.1;
    const MatrixXd M = random_matrix(g, kNu, kNu);
    p->R[i] = M * M.transpose() + MatrixXd::Identity(kNu, kNu);
    p->S_ux[i] = 0.05 * random_matrix(g, kNu, kNx);
    p->q[i] = 0.1 * random_matrix(g, kNx, 1);
    p->r[i] = 0.1 * random_matrix(g, kNu, 1);
  }
  const MatrixXd L = random_matrix(g, kNx, kNx);
  p->Q[kT] = L * L.transpose() + MatrixXd::Identity(kNx, kNx);
  p->q[kT] = random_matrix(g, kNx, 1);
  return p;
}

Settings<double> exact_settings() {
  Settings<double> s;
  s.regularisation_initial = 0.0;
  s.regularisation_min = 0.0;
  s.stop_expected_reduction = 1e-14;
  return s;
}

// Closed-form discrete-time Riccati recursion for the affine LQ problem (written independently of the
// solver, with dynamic-size Eigen): V_t(x) = 0.5 x'P_t x + p_t'x, u_t = k_t + K_t x.
struct Riccati {
  std::vector<MatrixXd> P, K;
  std::vector<VectorXd> p, k;
};
Riccati riccati(const Lq& lq) {
  Riccati r;
  r.P.resize(kT + 1);
  r.p.resize(kT + 1);
  r.K.resize(kT);
  r.k.resize(kT);
  r.P[kT] = lq.Q[kT];
  r.p[kT] = lq.q[kT];
  for (int t = kT - 1; t >= 0; --t) {
    const auto i = static_cast<std::size_t>(t);
    const MatrixXd A = lq.A[i], B = lq.B[i], Q = lq.Q[i], R = lq.R[i], S = lq.S_ux[i];
    const VectorXd c = lq.c[i], q = lq.q[i], rr = lq.r[i];
    const MatrixXd& P1 = r.P[i + 1];
    const VectorXd& p1 = r.p[i + 1];
    const MatrixXd H = R + B.transpose() * P1 * B;
    const MatrixXd G = S + B.transpose() * P1 * A;
    const VectorXd h = rr + B.transpose() * (P1 * c + p1);
    r.K[i] = -H.ldlt().solve(G);
    r.k[i] = -H.ldlt().solve(h);
    r.P[i] = Q + A.transpose() * P1 * A - G.transpose() * H.ldlt().solve(G);
    r.P[i] = 0.5 * (r.P[i] + r.P[i].transpose()).eval();
    r.p[i] = q + A.transpose() * (P1 * c + p1) + G.transpose() * r.k[i];
  }
  return r;
}

// The condensed problem: x = Phi x0 + Gam U + const; J(U) quadratic; returns the gradient of J at U
// and its Hessian (exact, built by finite composition, no Riccati).
struct Condensed {
  MatrixXd H;
  VectorXd g0;  // gradient at U = 0
};
Condensed condense(const Lq& lq, const VectorXd& x0) {
  const int n = kT * kNu;
  // Each x_t = a_t + M_t U.
  std::vector<VectorXd> a(kT + 1);
  std::vector<MatrixXd> M(kT + 1);
  a[0] = x0;
  M[0] = MatrixXd::Zero(kNx, n);
  for (int t = 0; t < kT; ++t) {
    const auto i = static_cast<std::size_t>(t);
    a[i + 1] = lq.A[i] * a[i] + lq.c[i];
    M[i + 1] = lq.A[i] * M[i];
    M[i + 1].block(0, t * kNu, kNx, kNu) += lq.B[i];
  }
  Condensed c{MatrixXd::Zero(n, n), VectorXd::Zero(n)};
  for (int t = 0; t <= kT; ++t) {
    const auto i = static_cast<std::size_t>(t);
    const MatrixXd Q = lq.Q[i];
    c.H += M[i].transpose() * Q * M[i];
    c.g0 += M[i].transpose() * (Q * a[i] + VectorXd(lq.q[i]));
    if (t < kT) {
      MatrixXd E = MatrixXd::Zero(kNu, n);
      E.block(0, t * kNu, kNu, kNu).setIdentity();
      const MatrixXd R = lq.R[i], S = lq.S_ux[i];
      c.H += E.transpose() * R * E + E.transpose() * S * M[i] + M[i].transpose() * S.transpose() * E;
      c.g0 += E.transpose() * (S * a[i] + VectorXd(lq.r[i]));
    }
  }
  return c;
}

VectorXd stack(const std::array<Vec<double, kNu>, kT>& us) {
  VectorXd U(kT * kNu);
  for (int t = 0; t < kT; ++t) U.segment(t * kNu, kNu) = us[static_cast<std::size_t>(t)];
  return U;
}

TEST(DdpLq, OneIterationMatchesRiccatiAndKkt) {
  const auto lq = make_lq(7);
  auto solver = std::make_unique<Solver<Lq, kT>>();
  solver->settings = exact_settings();
  Vec<double, kNx> x0;
  x0 << 0.5, -1.0, 0.25, 2.0;
  cold_start(solver->solution, Vec<double, kNu>::Zero());
  ASSERT_EQ(solver->solve(*lq, x0), SolverStatus::converged);
  const auto& sol = solver->solution;
  EXPECT_EQ(sol.iterations, 1);
  EXPECT_EQ(sol.last_step, 1.0);
  const Riccati ref = riccati(*lq);
  for (int t = 0; t < kT; ++t) {
    const auto i = static_cast<std::size_t>(t);
    EXPECT_LT((MatrixXd(sol.K[i]) - ref.K[i]).cwiseAbs().maxCoeff(), 1e-10) << "K at t=" << t;
    EXPECT_LT((MatrixXd(sol.V_xx[i]) - ref.P[i]).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + ref.P[i].norm()));
    // The optimal control of the closed form along the nominal: u = k + K x.
    const VectorXd u_ref = ref.k[i] + ref.K[i] * VectorXd(sol.x_bar[i]);
    EXPECT_LT((VectorXd(sol.u_bar[i]) - u_ref).cwiseAbs().maxCoeff(), 1e-10);
    // The value gradient at the nominal: V_x = P x + p.
    const VectorXd vx_ref = ref.P[i] * VectorXd(sol.x_bar[i]) + ref.p[i];
    EXPECT_LT((VectorXd(sol.V_x[i]) - vx_ref).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(sol.k[i].cwiseAbs().maxCoeff(), 1e-10);  // at the optimum the next step is zero
  }
  // Independent of Riccati altogether: the condensed KKT system H U = -g0.
  const Condensed c = condense(*lq, x0);
  const VectorXd U = c.H.ldlt().solve(-c.g0);
  EXPECT_LT((stack(sol.u_bar) - U).cwiseAbs().maxCoeff(), 1e-10);
  // The feedback law at the nominal reproduces the nominal plus the (zero) feed-forward step.
  EXPECT_LT((sol.feedback_law(3, sol.x_bar[3]) - sol.u_bar[3]).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(DdpLq, BoxQpMatchesActiveSetEnumeration) {
  std::mt19937 g(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  constexpr int N = 3;
  for (int trial = 0; trial < 200; ++trial) {
    const MatrixXd L = random_matrix(g, N, N);
    const Mat<double, N, N> H = L * L.transpose() + 0.1 * MatrixXd::Identity(N, N);
    const Vec<double, N> q = 3.0 * random_matrix(g, N, 1);
    Vec<double, N> lo, hi;
    for (int i = 0; i < N; ++i) {
      const double a = u(g), b = u(g);
      lo(i) = std::min(a, b);
      hi(i) = std::max(a, b);
    }
    BoxQpResult<double, N> r;
    box_qp<double, N>(H, q, lo, hi, Vec<double, N>::Zero(), 100, r);
    ASSERT_NE(r.status, BoxQpStatus::not_positive_definite);
    // Reference: enumerate every assignment free / at lower / at upper (3^N), keep the feasible minimum.
    double best = std::numeric_limits<double>::infinity();
    VectorXd best_x;
    for (int code = 0; code < 27; ++code) {
      int c = code;
      VectorXd x = VectorXd::Zero(N);
      std::vector<int> fr;
      for (int i = 0; i < N; ++i) {
        const int s = c % 3;
        c /= 3;
        if (s == 1) x(i) = lo(i);
        else if (s == 2) x(i) = hi(i);
        else fr.push_back(i);
      }
      if (!fr.empty()) {
        const int m = static_cast<int>(fr.size());
        MatrixXd Hf(m, m);
        VectorXd gf(m);
        for (int a = 0; a < m; ++a) {
          gf(a) = q(fr[static_cast<std::size_t>(a)]);
          for (int b = 0; b < N; ++b) {
            bool is_free = false;
            for (int f : fr) is_free = is_free || f == b;
            if (!is_free) gf(a) += H(fr[static_cast<std::size_t>(a)], b) * x(b);
          }
          for (int b = 0; b < m; ++b) Hf(a, b) = H(fr[static_cast<std::size_t>(a)], fr[static_cast<std::size_t>(b)]);
        }
        const VectorXd xf = -Hf.ldlt().solve(gf);
        for (int a = 0; a < m; ++a) x(fr[static_cast<std::size_t>(a)]) = xf(a);
      }
      bool feasible = true;
      for (int i = 0; i < N; ++i) feasible = feasible && x(i) >= lo(i) - 1e-12 && x(i) <= hi(i) + 1e-12;
      if (!feasible) continue;
      const double v = 0.5 * x.dot(MatrixXd(H) * x) + VectorXd(q).dot(x);
      if (v < best) {
        best = v;
        best_x = x;
      }
    }
    EXPECT_LT((VectorXd(r.x) - best_x).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial;
    for (int i = 0; i < N; ++i) {
      EXPECT_GE(r.x(i), lo(i));
      EXPECT_LE(r.x(i), hi(i));
    }
  }
}

TEST(DdpLq, ControlLimitedLqSatisfiesProjectedGradientConditions) {
  auto lq = make_lq(11);
  for (auto& l : lq->u_lower) l.setConstant(-0.3);
  for (auto& h : lq->u_upper) h.setConstant(0.4);
  auto solver = std::make_unique<Solver<Lq, kT>>();
  solver->settings.stop_expected_reduction = 1e-16;
  Vec<double, kNx> x0;
  x0 << 2.0, -3.0, 1.0, 4.0;
  cold_start(solver->solution, Vec<double, kNu>::Zero());
  const SolverStatus s = solver->solve(*lq, x0);
  ASSERT_TRUE(s == SolverStatus::converged) << to_string(s);
  const auto& sol = solver->solution;
  const Condensed c = condense(*lq, x0);
  const VectorXd U = stack(sol.u_bar);
  const VectorXd grad = c.H * U + c.g0;
  int clamped = 0;
  for (int j = 0; j < kT * kNu; ++j) {
    ASSERT_GE(U(j), -0.3);  // the limits hold exactly, no tolerance
    ASSERT_LE(U(j), 0.4);
    if (U(j) == -0.3) {
      EXPECT_GT(grad(j), -1e-7);
      ++clamped;
    } else if (U(j) == 0.4) {
      EXPECT_LT(grad(j), 1e-7);
      ++clamped;
    } else {
      EXPECT_LT(std::abs(grad(j)), 1e-6) << "free control " << j;
    }
  }
  EXPECT_GT(clamped, 0) << "the test must exercise the box";
  // Rows of K for clamped controls are zero.
  for (int t = 0; t < kT; ++t)
    for (int r = 0; r < kNu; ++r)
      if ((sol.clamped[static_cast<std::size_t>(t)] >> r) & 1u) {
        EXPECT_EQ(sol.K[static_cast<std::size_t>(t)].row(r).cwiseAbs().maxCoeff(), 0.0);
      }
}

TEST(DdpLq, SlicesAreBitIdenticalToOneSolveAndAllocationFree) {
  auto lq = make_lq(5);
  for (auto& l : lq->u_lower) l.setConstant(-0.5);
  for (auto& h : lq->u_upper) h.setConstant(0.5);
  auto a = std::make_unique<Solver<Lq, kT>>();
  auto b = std::make_unique<Solver<Lq, kT>>();
  Vec<double, kNx> x0;
  x0 << 1.0, 2.0, -1.0, 0.5;
  cold_start(a->solution, Vec<double, kNu>::Zero());
  cold_start(b->solution, Vec<double, kNu>::Zero());
  SolverStatus sa = SolverStatus::not_started;
  RETRO_EXPECT_NO_ALLOCATION(sa = a->solve(*lq, x0));
  ASSERT_TRUE(has_plan(sa));
  SolverStatus sb = begin(*lq, b->settings, b->workspace, b->solution, x0);
  int slices = 0;
  double last_cost = b->solution.cost;
  while (sb == SolverStatus::in_progress && slices < 1000) {
    sb = iterate(*lq, b->settings, b->workspace, b->solution, 1);
    EXPECT_LE(b->solution.cost, last_cost);  // accepted iterations never increase the cost
    last_cost = b->solution.cost;
    ++slices;
  }
  EXPECT_EQ(sa, sb);
  retro::test::BitHash ha, hb;
  for (int t = 0; t < kT; ++t) {
    ha.add(a->solution.u_bar[static_cast<std::size_t>(t)]);
    ha.add(a->solution.K[static_cast<std::size_t>(t)]);
    hb.add(b->solution.u_bar[static_cast<std::size_t>(t)]);
    hb.add(b->solution.K[static_cast<std::size_t>(t)]);
  }
  EXPECT_EQ(ha.value(), hb.value());
  EXPECT_EQ(iterate(*lq, b->settings, b->workspace, b->solution, 1), sb);  // finished stays finished
}

TEST(DdpLq, BadInputGivesStatusAndSafePlan) {
  auto lq = make_lq(9);
  auto solver = std::make_unique<Solver<Lq, kT>>();
  Vec<double, kNx> x0 = Vec<double, kNx>::Ones();
  x0(2) = std::numeric_limits<double>::quiet_NaN();
  cold_start(solver->solution, Vec<double, kNu>::Constant(1.0));
  EXPECT_EQ(solver->solve(*lq, x0), SolverStatus::non_finite_input);
  for (const auto& u : solver->solution.u_bar) EXPECT_TRUE(all_finite(u));
  for (const auto& x : solver->solution.x_bar) EXPECT_TRUE(all_finite(x));
  x0(2) = 0.0;
  solver->solution.u_bar[4](1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solver->solve(*lq, x0), SolverStatus::non_finite_input);
  lq->u_lower[2](0) = 1.0;  // lower > upper
  lq->u_upper[2](0) = -1.0;
  cold_start(solver->solution, Vec<double, kNu>::Zero());
  EXPECT_EQ(solver->solve(*lq, x0), SolverStatus::non_finite_input);
  // Iterating without begin.
  auto fresh = std::make_unique<Solver<Lq, kT>>();
  EXPECT_EQ(iterate(*lq, fresh->settings, fresh->workspace, fresh->solution, 3), SolverStatus::not_started);
  // Zero iteration budget: one backward pass, status iteration_budget, gains consistent with the nominal.
  auto lq2 = make_lq(9);
  fresh->settings.max_iterations = 0;
  cold_start(fresh->solution, Vec<double, kNu>::Zero());
  EXPECT_EQ(fresh->solve(*lq2, x0), SolverStatus::iteration_budget);
  EXPECT_GT(fresh->solution.k[0].norm(), 0.0);
}

TEST(DdpLq, ShiftDropsTheFirstStages) {
  auto s = std::make_unique<Solution<Lq, kT>>();
  for (int t = 0; t < kT; ++t) s->u_bar[static_cast<std::size_t>(t)].setConstant(double(t));
  shift(*s, 3);
  EXPECT_EQ(s->u_bar[0](0), 3.0);
  EXPECT_EQ(s->u_bar[kT - 4](1), double(kT - 1));
  EXPECT_EQ(s->u_bar[kT - 1](0), double(kT - 1));
}

// ---- the backward pass's kernels (kernels.hpp) against Eigen, at the sizes the solver uses and at
// sizes that take the fallback (M below the packet size) or odd tails -------------------------------
template <typename S, int M, int KD, int N>
void check_gemm(std::mt19937& g, double tol) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat<S, M, KD> X;
  Mat<S, KD, N> Y;
  Mat<S, M, N> C0;
  for (int j = 0; j < KD; ++j)
    for (int i = 0; i < M; ++i) X(i, j) = S(n(g));
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < KD; ++i) Y(i, j) = S(n(g));
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < M; ++i) C0(i, j) = S(n(g));
  const Mat<S, M, N> ref_set = (X.template cast<double>() * Y.template cast<double>()).template cast<S>();
  const Mat<S, M, N> ref_add = (C0.template cast<double>() + X.template cast<double>() * Y.template cast<double>()).template cast<S>();
  Mat<S, M, N> C;
  C.setConstant(S(7));
  kernels::gemm(X, Y, nullptr, C);
  EXPECT_LT(double((C - ref_set).cwiseAbs().maxCoeff()), tol) << M << "x" << KD << "x" << N << " set";
  kernels::gemm(X, Y, &C0, C);
  EXPECT_LT(double((C - ref_add).cwiseAbs().maxCoeff()), tol) << M << "x" << KD << "x" << N << " from C0";
  C = C0;
  kernels::gemm_acc(X, Y, C);  // C0 aliasing C
  EXPECT_LT(double((C - ref_add).cwiseAbs().maxCoeff()), tol) << M << "x" << KD << "x" << N << " in place";
  // gemv on the first column of Y, from y0 and from zero.
  const Vec<S, KD> v = Y.col(0);
  const Vec<S, M> y0 = C0.col(0);
  Vec<S, M> y;
  kernels::gemv(X, v, &y0, y);
  EXPECT_LT(double((y - ref_add.col(0)).cwiseAbs().maxCoeff()), tol) << M << "x" << KD << " gemv";
  kernels::gemv(X, v, nullptr, y);
  EXPECT_LT(double((y - ref_set.col(0)).cwiseAbs().maxCoeff()), tol) << M << "x" << KD << " gemv from zero";
  // transpose: exact.
  Mat<S, KD, M> Xt;
  kernels::transpose(X, Xt);
  EXPECT_EQ(Xt, X.transpose().eval()) << M << "x" << KD << " transpose";
}

// gemm_lower: the lower triangle of C0 + X Y + X2 Y2 against Eigen; mirror_lower makes it bit-symmetric.
template <typename S, int M, int KD, int KD2>
void check_gemm_lower(std::mt19937& g, double tol) {
  std::normal_distribution<double> n(0.0, 1.0);
  auto fill = [&](auto& m) {
    for (int j = 0; j < m.cols(); ++j)
      for (int i = 0; i < m.rows(); ++i) m(i, j) = S(n(g));
  };
  Mat<S, M, KD> X;
  Mat<S, KD, M> Y;
  Mat<S, M, KD2> X2;
  Mat<S, KD2, M> Y2;
  Mat<S, M, M> C0, C;
  fill(X), fill(Y), fill(X2), fill(Y2), fill(C0);
  const Mat<double, M, M> ref = C0.template cast<double>() + X.template cast<double>() * Y.template cast<double>() +
                                X2.template cast<double>() * Y2.template cast<double>();
  kernels::gemm_lower(X, Y, X2, Y2, C0, C);
  for (int j = 0; j < M; ++j)
    for (int i = j; i < M; ++i) EXPECT_LT(std::abs(double(C(i, j)) - ref(i, j)), tol) << M << ": (" << i << "," << j << ")";
  Mat<S, M, M> V;
  kernels::mirror_lower(C, V);
  EXPECT_EQ(V, V.transpose().eval());
  for (int j = 0; j < M; ++j)
    for (int i = j; i < M; ++i) EXPECT_EQ(V(i, j), C(i, j));
}

TEST(DdpKernels, GemmMatchesEigenAtEverySize) {
  std::mt19937 g(11);
  check_gemm<double, 14, 14, 14>(g, 1e-12);
  check_gemm<double, 14, 14, 7>(g, 1e-12);
  check_gemm<double, 14, 7, 14>(g, 1e-12);
  check_gemm<double, 14, 7, 7>(g, 1e-12);
  check_gemm<double, 7, 14, 7>(g, 1e-12);
  check_gemm<double, 7, 14, 14>(g, 1e-12);
  check_gemm<double, 13, 13, 13>(g, 1e-12);
  check_gemm<double, 13, 13, 7>(g, 1e-12);
  check_gemm<double, 20, 20, 20>(g, 1e-12);
  check_gemm<double, 4, 4, 4>(g, 1e-12);
  check_gemm<double, 5, 7, 3>(g, 1e-12);
  check_gemm<double, 2, 3, 5>(g, 1e-12);
  check_gemm<double, 1, 4, 1>(g, 1e-12);
  check_gemm<float, 14, 14, 14>(g, 1e-4f);
  check_gemm<float, 7, 14, 7>(g, 1e-4f);
  check_gemm<float, 9, 3, 17>(g, 1e-4f);
  check_gemm_lower<double, 14, 14, 7>(g, 1e-12);
  check_gemm_lower<double, 7, 14, 7>(g, 1e-12);
  check_gemm_lower<double, 20, 20, 7>(g, 1e-12);
  check_gemm_lower<double, 13, 13, 7>(g, 1e-12);
  check_gemm_lower<double, 3, 4, 2>(g, 1e-12);
  check_gemm_lower<float, 14, 14, 7>(g, 1e-4);
}

// LDL' and the gains' solve (K' = -B H^-1, k = -H^-1 b) against Eigen's LLT, at the solver's sizes
// (B with 14 rows: packets with the overlapping last one) and without packets (3 rows).
template <int M>
void check_solve(const Mat<double, 7, 7>& H, std::mt19937& g) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat<double, M, 7> B;
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < M; ++i) B(i, j) = n(g);
  Vec<double, 7> b;
  for (int i = 0; i < 7; ++i) b(i) = n(g);
  Mat<double, 7, 7> F = H;
  Vec<double, 7> neg_inv_d;
  ASSERT_TRUE((kernels::ldlt_in_place<double, 7>(F, neg_inv_d)));
  Mat<double, M, 7> X;
  Vec<double, 7> x;
  kernels::negated_spd_solve_right<double, M, 7>(F, neg_inv_d, B, X, &b, &x);
  const Eigen::LLT<Mat<double, 7, 7>> llt(H);
  const Mat<double, M, 7> X_ref = -llt.solve(B.transpose()).transpose();
  const Vec<double, 7> x_ref = -llt.solve(b);
  EXPECT_LT((X - X_ref).cwiseAbs().maxCoeff(), 1e-12 * X_ref.cwiseAbs().maxCoeff()) << M;
  EXPECT_LT((x - x_ref).cwiseAbs().maxCoeff(), 1e-12 * x_ref.cwiseAbs().maxCoeff()) << M;
  // The factor itself: H = L D L' with L unit lower (stored negated) and D = -1 / neg_inv_d.
  Mat<double, 7, 7> L = Mat<double, 7, 7>::Identity();
  for (int j = 0; j < 7; ++j)
    for (int i = j + 1; i < 7; ++i) L(i, j) = -F(i, j);
  const Vec<double, 7> D = (-neg_inv_d.array().inverse()).matrix();
  EXPECT_LT((L * D.asDiagonal() * L.transpose() - H).cwiseAbs().maxCoeff(), 1e-12 * H.cwiseAbs().maxCoeff());
  // Without the vector: the same X, bit for bit.
  Mat<double, M, 7> X2;
  kernels::negated_spd_solve_right<double, M, 7>(F, neg_inv_d, B, X2);
  EXPECT_EQ(X2, X);
}

TEST(DdpKernels, LdltAndTheGainsSolve) {
  std::mt19937 g(12);
  std::normal_distribution<double> n(0.0, 1.0);
  Mat<double, 7, 7> M;
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 7; ++i) M(i, j) = n(g);
  const Mat<double, 7, 7> H = M * M.transpose() + Mat<double, 7, 7>::Identity();
  check_solve<14>(H, g);
  check_solve<20>(H, g);
  check_solve<3>(H, g);
  // A masked factor (rows/columns 1 and 4 clamped) with those columns of B zero: exactly zero columns.
  BoxQpResult<double, 7> qp;
  ASSERT_TRUE((retro::ddp::detail::masked_factorise<double, 7>(H, (1u << 1) | (1u << 4), qp)));
  Mat<double, 7, 7> F;
  Vec<double, 7> neg_inv_d;
  kernels::ldlt_from_cholesky<double, 7>(qp.factor.matrixLLT(), F, neg_inv_d);
  Mat<double, 14, 7> Z;
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 14; ++i) Z(i, j) = (j == 1 || j == 4) ? 0.0 : n(g);
  Mat<double, 14, 7> Kt;
  kernels::negated_spd_solve_right<double, 14, 7>(F, neg_inv_d, Z, Kt);
  for (const int r : {1, 4})
    for (int i = 0; i < 14; ++i) EXPECT_EQ(Kt(i, r), 0.0);
  // On the free set it is -Z_f H_ff^-1.
  const std::array<int, 5> free_set{0, 2, 3, 5, 6};
  Mat<double, 5, 5> Hff;
  Mat<double, 14, 5> Zf, Ktf;
  for (int a = 0; a < 5; ++a) {
    Zf.col(a) = Z.col(free_set[static_cast<std::size_t>(a)]);
    Ktf.col(a) = Kt.col(free_set[static_cast<std::size_t>(a)]);
    for (int c = 0; c < 5; ++c) Hff(a, c) = H(free_set[static_cast<std::size_t>(a)], free_set[static_cast<std::size_t>(c)]);
  }
  const Mat<double, 14, 5> Ktf_ref = -Hff.llt().solve(Zf.transpose()).transpose();
  EXPECT_LT((Ktf - Ktf_ref).cwiseAbs().maxCoeff(), 1e-12 * Ktf_ref.cwiseAbs().maxCoeff());
  // Not positive definite, NaN or infinity in the lower triangle: rejected.
  Mat<double, 7, 7> bad = H;
  bad(3, 3) = -1.0;
  EXPECT_FALSE((kernels::ldlt_in_place<double, 7>(bad, neg_inv_d)));
  bad = H;
  bad(5, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE((kernels::ldlt_in_place<double, 7>(bad, neg_inv_d)));
  bad = H;
  bad(6, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE((kernels::ldlt_in_place<double, 7>(bad, neg_inv_d)));
}

// At the solver's own sizes (nx 14, nu 7: the packet kernels with the overlapping last packet), one
// backward pass on a random LQ equals the closed-form Riccati recursion; and a box that is not active
// gives bit for bit the step, gains and value function of the unbounded problem (the box QP is skipped
// when the unconstrained step is inside the box).
TEST(DdpLq, SolverSizesMatchRiccatiAndAnInactiveBoxChangesNoBit) {
  constexpr int NX = 14, NU = 7, N = 20;
  using Big = LqProblem<double, NX, NU, N>;
  std::mt19937 g(21);
  auto p = std::make_unique<Big>();
  for (int t = 0; t <= N; ++t) {
    const auto i = static_cast<std::size_t>(t);
    const MatrixXd L = random_matrix(g, NX, NX);
    p->Q[i] = L * L.transpose() * 0.1;
    if (t == N) break;
    p->A[i] = MatrixXd::Identity(NX, NX) + 0.1 * random_matrix(g, NX, NX);
    p->B[i] = random_matrix(g, NX, NU);
    p->c[i] = 0.1 * random_matrix(g, NX, 1);
    const MatrixXd M = random_matrix(g, NU, NU);
    p->R[i] = M * M.transpose() + MatrixXd::Identity(NU, NU);
    p->S_ux[i] = 0.05 * random_matrix(g, NU, NX);
    p->q[i] = 0.1 * random_matrix(g, NX, 1);
    p->r[i] = 0.1 * random_matrix(g, NU, 1);
  }
  auto a = std::make_unique<Solver<Big, N>>();
  a->settings = exact_settings();
  const Vec<double, NX> x0 = Vec<double, NX>::LinSpaced(-1.0, 1.0);
  cold_start(a->solution, Vec<double, NU>::Zero());
  ASSERT_EQ(a->solve(*p, x0), SolverStatus::converged);
  EXPECT_EQ(a->solution.iterations, 1);
  // Riccati (dynamic sizes, LDLT), the same recursion as riccati() above.
  MatrixXd P = p->Q[N];
  for (int t = N - 1; t >= 0; --t) {
    const auto i = static_cast<std::size_t>(t);
    const MatrixXd A = p->A[i], B = p->B[i];
    const MatrixXd H = MatrixXd(p->R[i]) + B.transpose() * P * B;
    const MatrixXd G = MatrixXd(p->S_ux[i]) + B.transpose() * P * A;
    const MatrixXd K = -H.ldlt().solve(G);
    P = MatrixXd(p->Q[i]) + A.transpose() * P * A - G.transpose() * H.ldlt().solve(G);
    P = 0.5 * (P + P.transpose()).eval();
    EXPECT_LT((MatrixXd(a->solution.K[i]) - K).cwiseAbs().maxCoeff(), 1e-10) << "K at t=" << t;
    EXPECT_LT((MatrixXd(a->solution.V_xx[i]) - P).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + P.norm())) << t;
  }
  // The same problem with a box far from every control: identical bits.
  auto boxed = std::make_unique<Big>(*p);
  for (auto& l : boxed->u_lower) l.setConstant(-1e6);
  for (auto& h : boxed->u_upper) h.setConstant(1e6);
  auto b = std::make_unique<Solver<Big, N>>();
  b->settings = exact_settings();
  cold_start(b->solution, Vec<double, NU>::Zero());
  ASSERT_EQ(b->solve(*boxed, x0), SolverStatus::converged);
  EXPECT_EQ(b->solution.iterations, a->solution.iterations);
  retro::test::BitHash ha, hb;
  for (int t = 0; t < N; ++t) {
    const auto i = static_cast<std::size_t>(t);
    EXPECT_EQ(b->solution.clamped[i], 0u);
    ha.add(a->solution.u_bar[i]);
    ha.add(a->solution.k[i]);
    ha.add(a->solution.K[i]);
    ha.add(a->solution.V_xx[i]);
    hb.add(b->solution.u_bar[i]);
    hb.add(b->solution.k[i]);
    hb.add(b->solution.K[i]);
    hb.add(b->solution.V_xx[i]);
  }
  EXPECT_EQ(ha.value(), hb.value());
}

}  // namespace
