// DDP benchmarks on the reference problems of shared/benchmarks/reference-problems.md that concern the
// DDP solver (docs/ddp.md has the table and the commands):
//   1. torque-form Panda reaching, T = 50, 100, 200, dt 0.01, no torque box (the peer has none):
//      cold solve, warm re-solve after a 5 cm target move and its baseline (a cold solve of the moved
//      target), the derivatives / backward / forward split per node, and Ipopt on the same single-
//      shooting transcription (T = 50) as a baseline measured in the same run;
//   3. random time-varying LQ, nu 7, N 100 (nx 14 is the reference; nx 7 and 20 bracket the sizes the
//      project cares about): the solver's backward pass, and a bare Riccati recursion written with
//      Eigen's default product, .noalias(), lazyProduct, and the symmetric form (triangular product,
//      selfadjointView().rankUpdate()), the default product being the baseline.
// Also (not a reference problem; issue #4 asks for both forms): the paper form, cold and warm.
// After Google Benchmark's own table the binary prints a summary: least CPU times over the repetitions, ratios against the
// baseline of the same run, and the peers' published figures labelled as outside numbers (the peers are
// not installed here). Nothing is asserted about time.
// Compiled twice: bench_ddp (RETRO_ARCH_FLAGS, -mavx2 -mfma) and bench_ddp_native (adds -march=native).
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "../../ddp/shooting_nlp.hpp"
#include "retro/ddp/lq_problem.hpp"
#include "retro/ddp/panda_paper_problem.hpp"
#include "retro/ddp/panda_torque_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/panda.hpp"

namespace {
using namespace retro;
using namespace retro::ddp;
using Torque = PandaTorqueProblem<double>;
using Paper = PandaPaperProblem<double>;

// The least CPU time over the repetitions: the machine this was measured on is shared, and contention
// only ever adds time, so the minimum is the estimate the summary uses.
double min_of(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); }

// ---- the solver's backward pass before the kernels of kernels.hpp (commit 32c83a1), kept verbatim as
// the same-run baseline of BM_P3_SolverBackwardPass and BM_P1_Phase<., backward>; its per-stage scratch
// (then in the Workspace) is a local struct. Not used by the solver.
namespace legacy {
inline constexpr std::size_t idx(int t) noexcept { return static_cast<std::size_t>(t); }
template <typename P>
struct Scratch {
  using S = typename P::Scalar;
  static constexpr int NX = P::NX;
  static constexpr int NU = P::NU;
  Vec<S, NX> Q_x = Vec<S, NX>::Zero();
  Vec<S, NU> Q_u = Vec<S, NU>::Zero();
  Mat<S, NX, NX> Q_xx = Mat<S, NX, NX>::Zero();
  Mat<S, NU, NX> Q_ux = Mat<S, NU, NX>::Zero();
  Mat<S, NU, NU> Q_uu_reg = Mat<S, NU, NU>::Zero();
  Mat<S, NX, NX> fxT_Vxx = Mat<S, NX, NX>::Zero();
  Mat<S, NU, NX> fuT_Vxx = Mat<S, NU, NX>::Zero();
  Mat<S, NX, NU> KT_Quu = Mat<S, NX, NU>::Zero();
  Mat<S, NX, NX> H_xx = Mat<S, NX, NX>::Zero();
  Mat<S, NU, NX> H_ux = Mat<S, NU, NX>::Zero();
  Mat<S, NU, NU> H_uu = Mat<S, NU, NU>::Zero();
};
template <Problem P, int T>
bool backward_pass(const P& problem, const Settings<typename P::Scalar>& settings, Workspace<P, T>& w,
                   Solution<P, T>& sol, Scratch<P>& x) noexcept {
  using S = typename P::Scalar;
  constexpr int NU = P::NU;
  sol.V_x[idx(T)] = w.l_x[idx(T)];
  sol.V_xx[idx(T)] = w.l_xx[idx(T)];
  w.d1 = S(0);
  w.d2 = S(0);
  S grad_sum = S(0);
  for (int t = T - 1; t >= 0; --t) {
    const auto i = idx(t);
    const auto& fx = sol.f_x[i];
    const auto& fu = sol.f_u[i];
    const auto& Vx1 = sol.V_x[i + 1];
    const auto& Vxx1 = sol.V_xx[i + 1];
    x.fxT_Vxx.noalias() = fx.transpose() * Vxx1;
    x.fuT_Vxx.noalias() = fu.transpose() * Vxx1;
    x.Q_x = w.l_x[i];
    x.Q_x.noalias() += fx.transpose() * Vx1;
    x.Q_u = w.l_u[i];
    x.Q_u.noalias() += fu.transpose() * Vx1;
    x.Q_xx = w.l_xx[i];
    x.Q_xx.noalias() += x.fxT_Vxx * fx;
    x.Q_ux = w.l_ux[i];
    x.Q_ux.noalias() += x.fuT_Vxx * fx;
    auto& Quu = sol.Q_uu[i];
    Quu = w.l_uu[i];
    Quu.noalias() += x.fuT_Vxx * fu;
    if constexpr (HasDynamicsHessian<P>) {
      if (settings.mode == SolverMode::full_ddp) {
        x.H_xx.setZero();
        x.H_ux.setZero();
        x.H_uu.setZero();
        problem.dynamics_hessian(w.data, sol.x_bar[i], sol.u_bar[i], t, Vx1, x.H_xx, x.H_ux, x.H_uu);
        x.Q_xx += x.H_xx;
        x.Q_ux += x.H_ux;
        Quu += x.H_uu;
      }
    }
    if (!all_finite(x.Q_u) || !all_finite(Quu) || !all_finite(x.Q_ux)) return false;
    x.Q_uu_reg = Quu;
    x.Q_uu_reg.diagonal().array() += w.regularisation;
    auto& k = sol.k[i];
    auto& K = sol.K[i];
    if (w.bounded) {
      const Vec<S, NU> lo = w.u_lower[i] - sol.u_bar[i];
      const Vec<S, NU> hi = w.u_upper[i] - sol.u_bar[i];
      box_qp<S, NU>(x.Q_uu_reg, x.Q_u, lo, hi, k, settings.box_qp_max_iterations, w.qp);
      if (w.qp.status == BoxQpStatus::not_positive_definite) return false;
      k = w.qp.x;
      sol.clamped[i] = w.qp.clamped;
      Mat<S, NU, P::NX> rhs = x.Q_ux;
      for (int r = 0; r < NU; ++r)
        if ((w.qp.clamped >> r) & 1u) rhs.row(r).setZero();
      K.noalias() = -w.qp.factor.solve(rhs);
    } else {
      if (!retro::ddp::detail::masked_factorise<S, NU>(x.Q_uu_reg, 0u, w.qp)) return false;
      k.noalias() = -w.qp.factor.solve(x.Q_u);
      K.noalias() = -w.qp.factor.solve(x.Q_ux);
      sol.clamped[i] = 0u;
    }
    // Value function (the unregularised Q_uu, as Tassa et al.): exact for clamped gains too.
    const Vec<S, NU> Quu_k = Quu * k;
    w.d1 += k.dot(x.Q_u);
    w.d2 += k.dot(Quu_k);
    auto& Vx = sol.V_x[i];
    auto& Vxx = sol.V_xx[i];
    Vx = x.Q_x;
    Vx.noalias() += K.transpose() * (Quu_k + x.Q_u);
    Vx.noalias() += x.Q_ux.transpose() * k;
    x.KT_Quu.noalias() = K.transpose() * Quu;
    Vxx = x.Q_xx;
    Vxx.noalias() += x.KT_Quu * K;
    Vxx.noalias() += K.transpose() * x.Q_ux;
    Vxx.noalias() += x.Q_ux.transpose() * K;
    Vxx = S(0.5) * (Vxx + Vxx.transpose()).eval();
    S gmax = S(0);
    for (int r = 0; r < NU; ++r) {
      const S g = std::abs(k(r)) / (std::abs(sol.u_bar[i](r)) + S(1));
      gmax = g > gmax ? g : gmax;
    }
    grad_sum += gmax;
  }
  sol.gradient_norm = grad_sum / S(T);
  sol.expected_reduction = std::abs(w.d1 + S(0.5) * w.d2);
  sol.regularisation = w.regularisation;
  return all_finite(sol.V_xx[0]) && all_finite(sol.V_x[0]);
}

}  // namespace legacy

// ---- reference problem 1 ------------------------------------------------------------------------------
// Box: the shipped torque box |tau| <= tau_max (box-DDP), or none (exactly the reference problem).
enum class Box { none, torque };

std::unique_ptr<Torque> reference_problem(Box box) {
  auto p = std::make_unique<Torque>();
  p->model = model::make_panda<double>();
  if (box == Box::none) p->model.tau_max.setConstant(std::numeric_limits<double>::infinity());
  p->dt = 0.01;
  p->cost.target = Vec3<double>(0.6, 0.0, 0.5);
  p->cost.q_ref = model::panda_home<double>();
  p->cost.qd_ref.setZero();
  model::ArmData<double> d;
  (void)model::gravity_torque(p->model, d, p->cost.q_ref, p->cost.u_ref);
  return p;
}
Vec<double, 14> reference_x0() { return Torque::initial_state(model::panda_home<double>(), model::JointVec<double>::Zero()); }
const Vec3<double> kMoves[6] = {{0.05, 0, 0}, {-0.05, 0, 0}, {0, 0.05, 0}, {0, -0.05, 0}, {0, 0, 0.05}, {0, 0, -0.05}};

template <int T>
int clamped_nodes(const Solution<Torque, T>& sol) {
  int n = 0;
  for (const auto c : sol.clamped) n += c != 0u;
  return n;
}

template <int T, Box kBox>
void BM_P1_Cold(benchmark::State& state) {
  auto p = reference_problem(kBox);
  auto s = std::make_unique<Solver<Torque, T>>();
  const auto x0 = reference_x0();
  SolverStatus st = SolverStatus::not_started;
  for (auto _ : state) {
    cold_start(s->solution, p->cost.u_ref);
    st = s->solve(*p, x0);
    benchmark::DoNotOptimize(s->solution.cost);
  }
  state.counters["iterations"] = s->solution.iterations;
  state.counters["converged"] = st == SolverStatus::converged;
  state.counters["cost"] = s->solution.cost;
  state.counters["clamped_nodes"] = clamped_nodes<T>(s->solution);
}

// Re-solve after a 5 cm move along +-x, +-y, +-z (cycled): warm from the plan converged on p*, or cold
// (the "multiple-run" baseline of the warm re-solve).
template <int T, bool kWarm>
void BM_P1_Resolve(benchmark::State& state) {
  auto p = reference_problem(Box::none);
  auto base = std::make_unique<Solver<Torque, T>>();
  auto s = std::make_unique<Solver<Torque, T>>();
  const auto x0 = reference_x0();
  cold_start(base->solution, p->cost.u_ref);
  (void)base->solve(*p, x0);
  const Vec3<double> p_star = p->cost.target;
  long k = 0, total_iters = 0, converged = 0;
  for (auto _ : state) {
    state.PauseTiming();
    if constexpr (kWarm) warm_start(s->solution, base->solution.u_bar);
    else cold_start(s->solution, p->cost.u_ref);
    p->cost.target = p_star + kMoves[k % 6];
    ++k;
    state.ResumeTiming();
    converged += s->solve(*p, x0) == SolverStatus::converged;
    total_iters += s->solution.iterations;
  }
  state.counters["iterations"] = double(total_iters) / double(std::max(1L, k));
  state.counters["converged"] = double(converged) / double(std::max(1L, k));
}

enum class Phase { derivatives, backward, forward, backward_legacy };
template <int T, Phase kPhase>
void BM_P1_Phase(benchmark::State& state) {
  auto p = reference_problem(Box::none);
  auto s = std::make_unique<Solver<Torque, T>>();
  const auto x0 = reference_x0();
  cold_start(s->solution, p->cost.u_ref);
  (void)begin(*p, s->settings, s->workspace, s->solution, x0);  // nominal = the cold rollout
  (void)backward_pass(*p, s->settings, s->workspace, s->solution);
  auto scratch = std::make_unique<legacy::Scratch<Torque>>();
  for (auto _ : state) {
    if constexpr (kPhase == Phase::derivatives) compute_derivatives(*p, s->workspace, s->solution);
    if constexpr (kPhase == Phase::backward) benchmark::DoNotOptimize(backward_pass(*p, s->settings, s->workspace, s->solution));
    if constexpr (kPhase == Phase::backward_legacy)
      benchmark::DoNotOptimize(legacy::backward_pass(*p, s->settings, s->workspace, s->solution, *scratch));
    if constexpr (kPhase == Phase::forward) benchmark::DoNotOptimize(forward_pass(*p, s->workspace, s->solution, 1.0));
    benchmark::ClobberMemory();
  }
}

// Ipopt (interior point, MUMPS, Gauss-Newton Hessian model, exact adjoint gradient) on the same
// problem from the same cold start. Tolerance 1e-8 on the (unscaled) KKT error.
template <int T>
void BM_P1_Ipopt(benchmark::State& state) {
  auto p = reference_problem(Box::none);
  const auto x0 = reference_x0();
  const std::vector<double> u0 = ddp::testing::repeated_controls<Torque, T>(p->cost.u_ref);
  ddp::testing::IpoptResult r;
  for (auto _ : state) {
    r = ddp::testing::solve_with_ipopt<Torque, T>(*p, x0, u0, 1e-8);
    benchmark::DoNotOptimize(r.cost);
  }
  state.counters["iterations"] = r.iterations;
  state.counters["converged"] = r.solved();
  state.counters["cost"] = r.cost;
}

BENCHMARK_TEMPLATE(BM_P1_Cold, 50, Box::none)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Cold, 100, Box::none)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Cold, 200, Box::none)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Cold, 50, Box::torque)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Resolve, 50, true)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Resolve, 100, true)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Resolve, 200, true)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Resolve, 50, false)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Resolve, 100, false)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Resolve, 200, false)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 50, Phase::derivatives)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 50, Phase::backward)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 50, Phase::forward)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 50, Phase::backward_legacy)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 100, Phase::derivatives)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 100, Phase::backward)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 100, Phase::forward)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 200, Phase::derivatives)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 200, Phase::backward)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 200, Phase::forward)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Phase, 200, Phase::backward_legacy)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P1_Ipopt, 50)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of)->Iterations(1);

// ---- paper form (not a reference problem): p* = (0.6, 0, 0.5), dt 0.01, velocity box ----------------
std::unique_ptr<Paper> paper_problem() {
  auto p = std::make_unique<Paper>();
  p->model = model::make_panda<double>();
  p->dt = 0.01;
  p->cost.target = Vec3<double>(0.6, 0.0, 0.5);
  return p;
}

template <int T, bool kWarm>
void BM_Paper_Solve(benchmark::State& state) {
  auto p = paper_problem();
  auto base = std::make_unique<Solver<Paper, T>>();
  auto s = std::make_unique<Solver<Paper, T>>();
  Paper::Data d;
  const Vec3<double> p_star = p->cost.target;
  cold_start(base->solution, Vec<double, 7>::Zero());
  (void)base->solve(*p, p->initial_state(d, model::panda_home<double>()));
  long k = 0, total_iters = 0;
  for (auto _ : state) {
    state.PauseTiming();
    if (kWarm) warm_start(s->solution, base->solution.u_bar);
    else cold_start(s->solution, Vec<double, 7>::Zero());
    p->cost.target = p_star + kMoves[k % 6];
    ++k;
    const auto x0 = p->initial_state(d, model::panda_home<double>());
    state.ResumeTiming();
    (void)s->solve(*p, x0);
    total_iters += s->solution.iterations;
  }
  state.counters["iterations"] = double(total_iters) / double(std::max(1L, k));
}
BENCHMARK_TEMPLATE(BM_Paper_Solve, 50, false)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_Paper_Solve, 50, true)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_Paper_Solve, 200, false)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_Paper_Solve, 200, true)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", min_of);

// ---- reference problem 3: random LQ, nu 7, N 100 ------------------------------------------------------
constexpr int kNu = 7, kN = 100;
template <int NX>
using Lq = LqProblem<double, NX, kNu, kN>;

template <int NX>
std::unique_ptr<Lq<NX>> random_lq() {
  std::mt19937 g(42);
  std::normal_distribution<double> n(0.0, 1.0);
  auto rnd = [&](auto& m) {
    for (int j = 0; j < m.cols(); ++j)
      for (int i = 0; i < m.rows(); ++i) m(i, j) = n(g);
  };
  auto p = std::make_unique<Lq<NX>>();
  for (int t = 0; t <= kN; ++t) {
    const auto i = static_cast<std::size_t>(t);
    Mat<double, NX, NX> L;
    rnd(L);
    p->Q[i] = L * L.transpose();
    if (t == kN) break;
    rnd(p->A[i]);
    p->A[i] *= 0.1 * std::sqrt(14.0 / NX);  // nx 14: 0.1; other sizes: the same growth of |x| over N
    p->A[i].diagonal().array() += 1.0;
    rnd(p->B[i]);
    Mat<double, kNu, kNu> M;
    rnd(M);
    p->R[i] = M * M.transpose();
    p->R[i].diagonal().array() += 1.0;
  }
  return p;
}

template <int NX>
void BM_P3_SolverBackwardPass(benchmark::State& state) {
  auto p = random_lq<NX>();
  auto s = std::make_unique<Solver<Lq<NX>, kN>>();
  s->settings.regularisation_initial = 0;
  cold_start(s->solution, Vec<double, kNu>::Zero());
  (void)begin(*p, s->settings, s->workspace, s->solution, Vec<double, NX>::Ones());
  bool ok = true;
  for (auto _ : state) {
    ok = backward_pass(*p, s->settings, s->workspace, s->solution);
    benchmark::DoNotOptimize(ok);
    benchmark::ClobberMemory();
  }
  if (!ok) state.SkipWithError("backward pass failed");
}

// The same, with the solver's previous backward pass (legacy::, the same-run baseline). Counters: the
// largest relative difference of V_xx[0] and of the gains K against the current backward pass.
template <int NX>
void BM_P3_LegacyBackwardPass(benchmark::State& state) {
  auto p = random_lq<NX>();
  auto s = std::make_unique<Solver<Lq<NX>, kN>>();
  auto scratch = std::make_unique<legacy::Scratch<Lq<NX>>>();
  s->settings.regularisation_initial = 0;
  cold_start(s->solution, Vec<double, kNu>::Zero());
  (void)begin(*p, s->settings, s->workspace, s->solution, Vec<double, NX>::Ones());
  bool ok = true;
  for (auto _ : state) {
    ok = legacy::backward_pass(*p, s->settings, s->workspace, s->solution, *scratch);
    benchmark::DoNotOptimize(ok);
    benchmark::ClobberMemory();
  }
  if (!ok) state.SkipWithError("backward pass failed");
  auto cur = std::make_unique<Solver<Lq<NX>, kN>>();
  cur->settings.regularisation_initial = 0;
  cold_start(cur->solution, Vec<double, kNu>::Zero());
  (void)begin(*p, cur->settings, cur->workspace, cur->solution, Vec<double, NX>::Ones());
  (void)backward_pass(*p, cur->settings, cur->workspace, cur->solution);
  double dv = 0, dk = 0;
  for (int t = 0; t < kN; ++t) {
    const auto i = static_cast<std::size_t>(t);
    dv = std::max(dv, (cur->solution.V_xx[i] - s->solution.V_xx[i]).norm() / s->solution.V_xx[i].norm());
    dk = std::max(dk, (cur->solution.K[i] - s->solution.K[i]).norm() / s->solution.K[i].norm());
  }
  state.counters["rel_diff_Vxx"] = dv;
  state.counters["rel_diff_K"] = dk;
}

// Backward pass + the forward rollout of the new controls (one factorisation and solve).
template <int NX>
void BM_P3_SolverFactoriseAndSolve(benchmark::State& state) {
  auto p = random_lq<NX>();
  auto s = std::make_unique<Solver<Lq<NX>, kN>>();
  s->settings.regularisation_initial = 0;
  cold_start(s->solution, Vec<double, kNu>::Zero());
  (void)begin(*p, s->settings, s->workspace, s->solution, Vec<double, NX>::Ones());
  for (auto _ : state) {
    benchmark::DoNotOptimize(backward_pass(*p, s->settings, s->workspace, s->solution));
    benchmark::DoNotOptimize(forward_pass(*p, s->workspace, s->solution, 1.0));
    benchmark::ClobberMemory();
  }
}

// The multiply-adds of one stage of the backward pass's products (nu = kNu): Q_x, Q_u (nx^2 + nu nx),
// f_x' V (nx^3), V f_u and Q_xu (2 nx^2 nu), Q_uu (nu^2 nx), L D L' (nu^3 / 6, rounded up), the gains
// and the step (nx + 1) nu (nu - 1), V_x (nu^2 + 2 nx nu), K' Q_uu (nx nu^2), and V_xx's lower
// triangle (nx (nx + 1) / 2 (nx + nu)). The products' own count, not what the packets compute (the
// overlapping packet of a 14-row column computes 2 rows twice).
constexpr double stage_multiply_adds(int nx, int nu) {
  return double(nx) * nx + double(nu) * nx + double(nx) * nx * nx + 2.0 * nx * nx * nu + double(nu) * nu * nx +
         double((nu * nu * nu + 5) / 6) + double(nx + 1) * nu * (nu - 1) + double(nu) * nu + 2.0 * nx * nu +
         double(nx) * nu * nu + double(nx) * (nx + 1) / 2.0 * (nx + nu);
}

// The core's fused multiply-add peak as this binary's flags reach it: 12 independent chains of packet
// FMAs (enough to cover the FMA latency times the number of FMA units), 2 flops per lane. Counter
// "gflops": flops per ns of CPU time.
using FmaPacket = Eigen::internal::packet_traits<double>::type;
constexpr int kFmaLanes = static_cast<int>(sizeof(FmaPacket) / sizeof(double));
void BM_FmaPeak(benchmark::State& state) {
  using P = FmaPacket;
  constexpr int kLanes = kFmaLanes;
  constexpr int kChains = 12;
  constexpr int kSteps = 4096;
  P acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = Eigen::internal::pset1<P>(1.0 + 1e-3 * c);
  const P a = Eigen::internal::pset1<P>(0.999999);
  const P b = Eigen::internal::pset1<P>(1e-7);
  for (auto _ : state) {
    for (int k = 0; k < kSteps; ++k) {
#pragma GCC unroll 12
      for (int c = 0; c < kChains; ++c) acc[c] = Eigen::internal::pmadd(acc[c], a, b);
    }
    for (int c = 0; c < kChains; ++c) benchmark::DoNotOptimize(acc[c]);
  }
  state.counters["fma_per_iteration"] = static_cast<double>(kLanes) * kChains * kSteps;
}

// A bare Riccati recursion P_t = Q + A'PA - G'H^-1 G, H = R + B'PB, G = B'PA, K = -H^-1 G, written four
// ways. `symmetric` computes only the lower triangle of A'PA (Eigen's triangular product) and
// subtracts M'M, M = L^-1 G (H = LL'), by selfadjointView().rankUpdate(), then mirrors the triangle.
enum class Product { plain, noalias, lazy, symmetric };

template <int NX>
struct Riccati {
  std::array<Mat<double, NX, NX>, kN + 1> P;
  std::array<Mat<double, kNu, NX>, kN> K;
  Mat<double, NX, NX> AtP;
  Mat<double, kNu, NX> BtP;
  Mat<double, kNu, kNu> H;
  Mat<double, kNu, NX> G;
  Mat<double, kNu, NX> M;
  Eigen::LLT<Mat<double, kNu, kNu>> llt;

  template <Product kP>
  void run(const Lq<NX>& p) {
    P[kN] = p.Q[kN];
    for (int t = kN - 1; t >= 0; --t) {
      const auto i = static_cast<std::size_t>(t);
      const auto& A = p.A[i];
      const auto& B = p.B[i];
      if constexpr (kP == Product::plain) {
        AtP = A.transpose() * P[i + 1];
        BtP = B.transpose() * P[i + 1];
        H = p.R[i] + BtP * B;
        G = BtP * A;
        llt.compute(H);
        K[i] = -llt.solve(G);
        P[i] = p.Q[i] + AtP * A + G.transpose() * K[i];
      } else if constexpr (kP == Product::noalias) {
        AtP.noalias() = A.transpose() * P[i + 1];
        BtP.noalias() = B.transpose() * P[i + 1];
        H = p.R[i];
        H.noalias() += BtP * B;
        G.noalias() = BtP * A;
        llt.compute(H);
        K[i] = -llt.solve(G);
        P[i] = p.Q[i];
        P[i].noalias() += AtP * A;
        P[i].noalias() += G.transpose() * K[i];
      } else if constexpr (kP == Product::lazy) {
        AtP = A.transpose().lazyProduct(P[i + 1]);
        BtP = B.transpose().lazyProduct(P[i + 1]);
        H = p.R[i] + BtP.lazyProduct(B);
        G = BtP.lazyProduct(A);
        llt.compute(H);
        K[i] = -llt.solve(G);
        P[i] = p.Q[i] + AtP.lazyProduct(A) + G.transpose().lazyProduct(K[i]);
      } else {
        AtP.noalias() = A.transpose() * P[i + 1];
        BtP.noalias() = B.transpose() * P[i + 1];
        H = p.R[i];
        H.noalias() += BtP * B;
        G.noalias() = BtP * A;
        llt.compute(H);
        M = G;
        llt.matrixL().solveInPlace(M);
        K[i] = -llt.matrixU().solve(M);
        P[i] = p.Q[i];
        P[i].template triangularView<Eigen::Lower>() += AtP * A;
        P[i].template selfadjointView<Eigen::Lower>().rankUpdate(M.transpose(), -1.0);
        P[i].template triangularView<Eigen::StrictlyUpper>() = P[i].transpose();
      }
    }
  }
};

template <int NX, Product kP>
void BM_P3_Riccati(benchmark::State& state) {
  auto p = random_lq<NX>();
  auto r = std::make_unique<Riccati<NX>>();
  for (auto _ : state) {
    r->template run<kP>(*p);
    benchmark::DoNotOptimize(r->P[0](0, 0));
    benchmark::ClobberMemory();
  }
  // The variants compute the same recursion: relative difference of P_0 against the default product.
  auto ref = std::make_unique<Riccati<NX>>();
  ref->template run<Product::plain>(*p);
  state.counters["rel_diff_P0"] = (r->P[0] - ref->P[0]).norm() / ref->P[0].norm();
}

#define RETRO_P3(NX)                                                                      \
  BENCHMARK_TEMPLATE(BM_P3_SolverBackwardPass, NX)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);       \
  BENCHMARK_TEMPLATE(BM_P3_LegacyBackwardPass, NX)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);       \
  BENCHMARK_TEMPLATE(BM_P3_Riccati, NX, Product::plain)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);   \
  BENCHMARK_TEMPLATE(BM_P3_Riccati, NX, Product::noalias)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of); \
  BENCHMARK_TEMPLATE(BM_P3_Riccati, NX, Product::lazy)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);    \
  BENCHMARK_TEMPLATE(BM_P3_Riccati, NX, Product::symmetric)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of)
RETRO_P3(7);
RETRO_P3(14);
RETRO_P3(20);
BENCHMARK(BM_FmaPeak)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(BM_P3_SolverFactoriseAndSolve, 14)->Unit(benchmark::kMicrosecond)->ComputeStatistics("min", min_of);

// ---- the summary ---------------------------------------------------------------------------------------
// Collects the least CPU time of every benchmark over its repetitions (the "min" statistic with
// --benchmark_repetitions, otherwise the least of the runs) and prints the ratios after the table.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  struct Figure {
    double cpu_us = 0;
    std::map<std::string, double> counters;
  };

  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.error_occurred) continue;
      const std::string key = r.run_name.function_name;  // no arguments; drops /iterations:N
      const double us = r.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(r.time_unit) * 1e6;
      Figure f;
      f.cpu_us = us;
      for (const auto& [name, c] : r.counters) f.counters[name] = c.value;
      if (r.run_type == Run::RT_Aggregate) {
        if (r.aggregate_name == "min") median_[key] = f;
      } else {
        samples_[key].push_back(f);
      }
    }
  }

  void Finalize() override {
    ConsoleReporter::Finalize();
    for (auto& [key, v] : samples_) {
      if (median_.count(key) != 0 || v.empty()) continue;
      median_[key] = *std::min_element(v.begin(), v.end(),
                                       [](const Figure& a, const Figure& b) { return a.cpu_us < b.cpu_us; });
    }
    print();
  }

 private:
  const Figure* get(const std::string& key) const {
    const auto it = median_.find(key);
    return it == median_.end() ? nullptr : &it->second;
  }
  static double counter(const Figure* f, const char* name) {
    if (f == nullptr) return std::nan("");
    const auto it = f->counters.find(name);
    return it == f->counters.end() ? std::nan("") : it->second;
  }

  void print() const {
    std::printf("\n==== summary (least CPU time over the repetitions of this run) ====\n");
    std::printf("Reference problem 1, torque-form Panda, dt 0.01, no torque box, cold start u = g(q0):\n");
    std::printf("  %4s %6s %10s %12s %10s %9s %14s %12s | outside (peer, not run here): %s\n", "T", "iters",
                "cold ms", "per iter ms", "warm ms", "warm it", "cold-moved ms", "warm speed-up",
                "Crocoddyl side by side: iters / cold ms / per iter ms");
    const int Ts[3] = {50, 100, 200};
    // Crocoddyl 3.0.1 rebuilt on this machine class and run side by side on the same problem (the same
    // iterations), -march=native build, median of 11 runs (shared/benchmarks/reference-problems.md,
    // "Side by side, 2026-12-21"); outside figures, not run here.
    const int peer_iters[3] = {9, 10, 16};
    const double peer_cold[3] = {6.15, 13.85, 58.97};
    const double peer_iter[3] = {0.683, 1.385, 3.686};
    for (int i = 0; i < 3; ++i) {
      const std::string t = std::to_string(Ts[i]);
      const Figure* cold = get("BM_P1_Cold<" + t + ", Box::none>");
      const Figure* warm = get("BM_P1_Resolve<" + t + ", true>");
      const Figure* moved = get("BM_P1_Resolve<" + t + ", false>");
      if (cold == nullptr) continue;
      const double it = counter(cold, "iterations");
      std::printf("  %4d %6.0f %10.3f %12.4f %10.3f %9.2f %14.3f %11.2fx | %d / %.1f / %.2f (retro per iter %.2fx faster; 3x: %s)\n",
                  Ts[i], it, cold->cpu_us * 1e-3, cold->cpu_us * 1e-3 / it, warm ? warm->cpu_us * 1e-3 : NAN,
                  counter(warm, "iterations"), moved ? moved->cpu_us * 1e-3 : NAN,
                  (warm && moved) ? moved->cpu_us / warm->cpu_us : NAN, peer_iters[i], peer_cold[i], peer_iter[i],
                  peer_iter[i] / (cold->cpu_us * 1e-3 / it), peer_iter[i] / (cold->cpu_us * 1e-3 / it) >= 3.0 ? "yes" : "no");
    }
    if (const Figure* boxed = get("BM_P1_Cold<50, Box::torque>"))
      std::printf("  T = 50 with the shipped torque box (box-DDP): %.3f ms, %.0f iterations, %.0f clamped nodes\n",
                  boxed->cpu_us * 1e-3, counter(boxed, "iterations"), counter(boxed, "clamped_nodes"));
    std::printf("  split per node (us): %4s %12s %9s %8s %8s | Crocoddyl side by side, T = 50: 6.26 / 2.88 / 2.21\n", "T",
                "derivatives", "backward", "forward", "sum");
    for (const int T : {50, 100, 200}) {
      const std::string t = std::to_string(T);
      const Figure* d = get("BM_P1_Phase<" + t + ", Phase::derivatives>");
      const Figure* b = get("BM_P1_Phase<" + t + ", Phase::backward>");
      const Figure* f = get("BM_P1_Phase<" + t + ", Phase::forward>");
      if (d == nullptr || b == nullptr || f == nullptr) continue;
      std::printf("                       %4d %12.2f %9.2f %8.2f %8.2f", T, d->cpu_us / T, b->cpu_us / T,
                  f->cpu_us / T, (d->cpu_us + b->cpu_us + f->cpu_us) / T);
      if (const Figure* bl = get("BM_P1_Phase<" + t + ", Phase::backward_legacy>"))
        std::printf("   (previous backward pass, same run: %.2f us, %.2fx)", bl->cpu_us / T, bl->cpu_us / b->cpu_us);
      std::printf("\n");
    }
    const Figure* ip = get("BM_P1_Ipopt<50>");
    const Figure* c50 = get("BM_P1_Cold<50, Box::none>");
    if (ip != nullptr && c50 != nullptr) {
      const double dc = counter(c50, "cost"), ic = counter(ip, "cost");
      std::printf("  baseline in this run, Ipopt (same transcription, same start, tol 1e-8), T = 50: %.1f ms, %.0f "
                  "iterations, converged %.0f, cost %.10g vs DDP %.10g (rel. diff %.2g): DDP %.1fx faster\n",
                  ip->cpu_us * 1e-3, counter(ip, "iterations"), counter(ip, "converged"), ic, dc,
                  std::abs(ic - dc) / std::abs(dc), ip->cpu_us / c50->cpu_us);
    }
    std::printf("Paper form (not a reference problem), dt 0.01, 5 cm moves around (0.6, 0, 0.5):\n");
    for (const int T : {50, 200}) {
      const std::string t = std::to_string(T);
      const Figure* c = get("BM_Paper_Solve<" + t + ", false>");
      const Figure* w = get("BM_Paper_Solve<" + t + ", true>");
      if (c == nullptr || w == nullptr) continue;
      std::printf("  T %3d: cold %.3f ms (%.1f it, %.4f ms/it), warm %.3f ms (%.1f it): speed-up %.2fx\n", T,
                  c->cpu_us * 1e-3, counter(c, "iterations"), c->cpu_us * 1e-3 / counter(c, "iterations"),
                  w->cpu_us * 1e-3, counter(w, "iterations"), c->cpu_us / w->cpu_us);
    }
    std::map<int, double> sb_per_stage;
    std::printf("Reference problem 3, random LQ, nu 7, N 100, us per stage; ratio = default product / variant "
                "(> 1: faster than the default product):\n");
    std::printf("  %3s %22s %15s %15s %15s %15s | outside (nx 14): HPIPM 0.70, plain Eigen 2.08\n", "nx",
                "solver backward pass", "default", "noalias", "lazyProduct", "symmetric");
    for (const int nx : {7, 14, 20}) {
      const std::string n = std::to_string(nx);
      const Figure* sb = get("BM_P3_SolverBackwardPass<" + n + ">");
      const Figure* v[4] = {get("BM_P3_Riccati<" + n + ", Product::plain>"),
                            get("BM_P3_Riccati<" + n + ", Product::noalias>"),
                            get("BM_P3_Riccati<" + n + ", Product::lazy>"),
                            get("BM_P3_Riccati<" + n + ", Product::symmetric>")};
      if (sb != nullptr) sb_per_stage[nx] = sb->cpu_us / kN;
      if (sb == nullptr || v[0] == nullptr) continue;
      const double base = v[0]->cpu_us;
      std::printf("  %3d %9.3f (%5.2fx)    ", nx, sb->cpu_us / kN, base / sb->cpu_us);
      for (const Figure* f : v) {
        if (f == nullptr) std::printf(" %15s", "-");
        else std::printf(" %7.3f (%5.2fx)", f->cpu_us / kN, base / f->cpu_us);
      }
      double worst = 0;
      for (const Figure* f : v) worst = std::max(worst, counter(f, "rel_diff_P0"));
      std::printf("   max rel. diff of P_0 vs default %.1g\n", worst);
      if (const Figure* lb = get("BM_P3_LegacyBackwardPass<" + n + ">"))
        std::printf("      previous solver backward pass (same run) %.3f us per stage: the current one is %.2fx faster "
                    "(max rel. diff V_xx %.1g, K %.1g)\n",
                    lb->cpu_us / kN, lb->cpu_us / sb->cpu_us, counter(lb, "rel_diff_Vxx"), counter(lb, "rel_diff_K"));
    }
    if (const Figure* pk = get("BM_FmaPeak")) {
      // The peak from the least time (the summary's estimate): flops over the least CPU time.
      const double peak = 2.0 * counter(pk, "fma_per_iteration") / (pk->cpu_us * 1e3);
      std::printf("  measured FMA peak of this binary (BM_FmaPeak, packet of %d doubles): %.1f GFLOP/s\n",
                  kFmaLanes, peak);
      for (const int nx : {7, 14, 20}) {
        if (sb_per_stage.count(nx) == 0) continue;
        const double flops = 2.0 * stage_multiply_adds(nx, kNu);
        const double rate = flops / (sb_per_stage[nx] * 1e3);
        std::printf("  nx %2d backward pass: %.3f us per stage, %.0f flops per stage, %.1f GFLOP/s = %.0f%% of the "
                    "measured peak%s\n", nx, sb_per_stage[nx], flops, rate, 100.0 * rate / peak,
                    nx == 14 ? " (goal: 0.9 us with -mavx2 -mfma, 0.6 us with -march=native)" : "");
      }
    }
    if (const Figure* fs = get("BM_P3_SolverFactoriseAndSolve<14>"))
      std::printf("  nx 14 solver backward pass + forward rollout (factorise and solve): %.1f us (outside: HPIPM 70)\n",
                  fs->cpu_us);
  }

  std::map<std::string, Figure> median_;
  std::map<std::string, std::vector<Figure>> samples_;
};

template <typename P, int T>
void print_footprint(const char* name) {
  std::printf("footprint %-22s T=%3d  Workspace %8zu B  Solution %8zu B  problem %6zu B  total %8zu B\n", name, T,
              sizeof(Workspace<P, T>), sizeof(Solution<P, T>), sizeof(P),
              sizeof(Workspace<P, T>) + sizeof(Solution<P, T>) + sizeof(P));
}

}  // namespace

int main(int argc, char** argv) {
  print_footprint<Paper, 50>("PandaPaperProblem");
  print_footprint<Paper, 100>("PandaPaperProblem");
  print_footprint<Paper, 200>("PandaPaperProblem");
  print_footprint<Torque, 50>("PandaTorqueProblem");
  print_footprint<Torque, 100>("PandaTorqueProblem");
  print_footprint<Torque, 200>("PandaTorqueProblem");
  std::fflush(stdout);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
