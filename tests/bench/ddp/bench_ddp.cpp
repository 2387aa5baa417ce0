// DDP benchmarks on the reference problems of docs/ddp.md (shared/benchmarks/reference-problems.md):
//   1. torque-form Panda reaching, T = 50, 100, 200: cold solve, warm re-solve after a 5 cm target move,
//      per-iteration time, and the derivatives / backward / forward split per node;
//   3. random time-varying LQ, nx 14, nu 7, N 100: one Riccati factorisation (the solver's backward
//      pass) and solve, plus a plain Riccati kernel written three ways (default product, noalias,
//      lazyProduct).
// Every figure is printed with its ratio to the peer figure (peer / retro: > 1 means retro is faster).
// Compiled twice: bench_ddp (RETRO_ARCH_FLAGS, -mavx2 -mfma) and bench_ddp_native (-march=native).
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <cstdio>
#include <memory>
#include <random>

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

std::unique_ptr<Torque> reference_problem() {
  auto p = std::make_unique<Torque>();
  p->model = model::make_panda<double>();
  p->dt = 0.01;
  p->cost.target = Vec3<double>(0.6, 0.0, 0.5);
  p->cost.q_ref = model::panda_home<double>();
  model::ArmData<double> d;
  (void)model::gravity_torque(p->model, d, p->cost.q_ref, p->cost.u_ref);
  return p;
}
Vec<double, 14> reference_x0() { return Torque::initial_state(model::panda_home<double>(), model::JointVec<double>::Zero()); }

// Peer (Crocoddyl) figures of reference problem 1, ms per iteration / ms cold solve.
double peer_iteration_ms(int T) { return T == 50 ? 0.83 : (T == 100 ? 1.79 : 3.66); }
double peer_cold_ms(int T) { return T == 50 ? 8.3 : (T == 100 ? 19.7 : 58.5); }

template <int T>
void BM_Problem1_ColdSolve(benchmark::State& state) {
  auto p = reference_problem();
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
  state.counters["solve_ms"] = benchmark::Counter(1e-3, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["per_iter_ms"] = benchmark::Counter(1e-3 / std::max(1, s->solution.iterations),
                                                     benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["peer_cold_ms"] = peer_cold_ms(T);
  state.counters["peer_iter_ms"] = peer_iteration_ms(T);
}

// Warm re-solve after a 5 cm move along +-x, +-y, +-z (cycled), from the solution converged on p*.
template <int T>
void BM_Problem1_WarmSolve(benchmark::State& state) {
  auto p = reference_problem();
  auto base = std::make_unique<Solver<Torque, T>>();
  auto s = std::make_unique<Solver<Torque, T>>();
  const auto x0 = reference_x0();
  cold_start(base->solution, p->cost.u_ref);
  (void)base->solve(*p, x0);
  const Vec3<double> p_star = p->cost.target;
  const Vec3<double> moves[6] = {{0.05, 0, 0}, {-0.05, 0, 0}, {0, 0.05, 0}, {0, -0.05, 0}, {0, 0, 0.05}, {0, 0, -0.05}};
  int k = 0;
  long total_iters = 0, solves = 0;
  for (auto _ : state) {
    state.PauseTiming();
    s->solution.u_bar = base->solution.u_bar;
    p->cost.target = p_star + moves[k % 6];
    ++k;
    state.ResumeTiming();
    (void)s->solve(*p, x0);
    total_iters += s->solution.iterations;
    ++solves;
  }
  state.counters["iterations"] = double(total_iters) / double(std::max(1L, solves));
}

enum class Phase { derivatives, backward, forward };
template <int T, Phase kPhase>
void BM_Problem1_Phase(benchmark::State& state) {
  auto p = reference_problem();
  auto s = std::make_unique<Solver<Torque, T>>();
  const auto x0 = reference_x0();
  cold_start(s->solution, p->cost.u_ref);
  (void)begin(*p, s->settings, s->workspace, s->solution, x0);  // nominal = the cold rollout
  (void)backward_pass(*p, s->settings, s->workspace, s->solution);
  for (auto _ : state) {
    if constexpr (kPhase == Phase::derivatives) compute_derivatives(*p, s->workspace, s->solution);
    if constexpr (kPhase == Phase::backward) benchmark::DoNotOptimize(backward_pass(*p, s->settings, s->workspace, s->solution));
    if constexpr (kPhase == Phase::forward) benchmark::DoNotOptimize(forward_pass(*p, s->workspace, s->solution, 1.0));
    benchmark::ClobberMemory();
  }
  const double peer_us = kPhase == Phase::derivatives ? 10.5 : (kPhase == Phase::backward ? 3.4 : 3.9);
  state.counters["per_node_us"] =
      benchmark::Counter(1e-6 * T, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["peer_per_node_us"] = peer_us;
}

BENCHMARK_TEMPLATE(BM_Problem1_ColdSolve, 50)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Problem1_ColdSolve, 100)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Problem1_ColdSolve, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Problem1_WarmSolve, 50)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Problem1_WarmSolve, 100)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Problem1_WarmSolve, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Problem1_Phase, 50, Phase::derivatives)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem1_Phase, 50, Phase::backward)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem1_Phase, 50, Phase::forward)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem1_Phase, 200, Phase::derivatives)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem1_Phase, 200, Phase::backward)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem1_Phase, 200, Phase::forward)->Unit(benchmark::kMicrosecond);

// ---- reference problem 3: random LQ, nx 14, nu 7, N 100 ------------------------------------------------
constexpr int kNx = 14, kNu = 7, kN = 100;
using Lq = LqProblem<double, kNx, kNu, kN>;

std::unique_ptr<Lq> random_lq() {
  std::mt19937 g(42);
  std::normal_distribution<double> n(0.0, 1.0);
  auto rnd = [&](auto& m) {
    for (int j = 0; j < m.cols(); ++j)
      for (int i = 0; i < m.rows(); ++i) m(i, j) = n(g);
  };
  auto p = std::make_unique<Lq>();
  for (int t = 0; t <= kN; ++t) {
    const auto i = static_cast<std::size_t>(t);
    Mat<double, kNx, kNx> L;
    rnd(L);
    p->Q[i] = L * L.transpose();
    if (t == kN) break;
    rnd(p->A[i]);
    p->A[i] *= 0.1;
    p->A[i].diagonal().array() += 1.0;
    rnd(p->B[i]);
    Mat<double, kNu, kNu> M;
    rnd(M);
    p->R[i] = M * M.transpose();
    p->R[i].diagonal().array() += 1.0;
  }
  return p;
}

void BM_Problem3_SolverBackwardPass(benchmark::State& state) {
  auto p = random_lq();
  auto s = std::make_unique<Solver<Lq, kN>>();
  s->settings.regularisation_initial = 0;
  cold_start(s->solution, Vec<double, kNu>::Zero());
  (void)begin(*p, s->settings, s->workspace, s->solution, Vec<double, kNx>::Ones());
  for (auto _ : state) {
    benchmark::DoNotOptimize(backward_pass(*p, s->settings, s->workspace, s->solution));
    benchmark::ClobberMemory();
  }
  state.counters["per_stage_us"] =
      benchmark::Counter(1e-6 * kN, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["peer_hpipm_per_stage_us"] = 0.70;
  state.counters["peer_eigen_per_stage_us"] = 2.08;
}

// Backward pass + the forward rollout of the new controls (factorisation and solve).
void BM_Problem3_SolverFactoriseAndSolve(benchmark::State& state) {
  auto p = random_lq();
  auto s = std::make_unique<Solver<Lq, kN>>();
  s->settings.regularisation_initial = 0;
  cold_start(s->solution, Vec<double, kNu>::Zero());
  (void)begin(*p, s->settings, s->workspace, s->solution, Vec<double, kNx>::Ones());
  for (auto _ : state) {
    benchmark::DoNotOptimize(backward_pass(*p, s->settings, s->workspace, s->solution));
    benchmark::DoNotOptimize(forward_pass(*p, s->workspace, s->solution, 1.0));
    benchmark::ClobberMemory();
  }
  state.counters["per_stage_us"] =
      benchmark::Counter(1e-6 * kN, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["peer_hpipm_us"] = 70;
}

// A plain Riccati recursion (P, K) written three ways, to measure Eigen's product variants.
enum class Product { plain, noalias, lazy };
template <Product kP>
void BM_Problem3_RiccatiKernel(benchmark::State& state) {
  auto p = random_lq();
  std::array<Mat<double, kNx, kNx>, kN + 1> P;
  std::array<Mat<double, kNu, kNx>, kN> K;
  Mat<double, kNx, kNx> AtP;
  Mat<double, kNu, kNx> BtP;
  Mat<double, kNu, kNu> H;
  Mat<double, kNu, kNx> G;
  Eigen::LLT<Mat<double, kNu, kNu>> llt;
  for (auto _ : state) {
    P[kN] = p->Q[kN];
    for (int t = kN - 1; t >= 0; --t) {
      const auto i = static_cast<std::size_t>(t);
      const auto& A = p->A[i];
      const auto& B = p->B[i];
      if constexpr (kP == Product::plain) {
        AtP = A.transpose() * P[i + 1];
        BtP = B.transpose() * P[i + 1];
        H = p->R[i] + BtP * B;
        G = BtP * A;
        llt.compute(H);
        K[i] = -llt.solve(G);
        P[i] = p->Q[i] + AtP * A + G.transpose() * K[i];
      } else if constexpr (kP == Product::noalias) {
        AtP.noalias() = A.transpose() * P[i + 1];
        BtP.noalias() = B.transpose() * P[i + 1];
        H = p->R[i];
        H.noalias() += BtP * B;
        G.noalias() = BtP * A;
        llt.compute(H);
        K[i] = -llt.solve(G);
        P[i] = p->Q[i];
        P[i].noalias() += AtP * A;
        P[i].noalias() += G.transpose() * K[i];
      } else {
        AtP = A.transpose().lazyProduct(P[i + 1]);
        BtP = B.transpose().lazyProduct(P[i + 1]);
        H = p->R[i] + BtP.lazyProduct(B);
        G = BtP.lazyProduct(A);
        llt.compute(H);
        K[i] = -llt.solve(G);
        P[i] = p->Q[i] + AtP.lazyProduct(A) + G.transpose().lazyProduct(K[i]);
      }
    }
    benchmark::DoNotOptimize(P[0](0, 0));
    benchmark::ClobberMemory();
  }
  state.counters["per_stage_us"] =
      benchmark::Counter(1e-6 * kN, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Problem3_SolverBackwardPass)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Problem3_SolverFactoriseAndSolve)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem3_RiccatiKernel, Product::plain)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem3_RiccatiKernel, Product::noalias)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Problem3_RiccatiKernel, Product::lazy)->Unit(benchmark::kMicrosecond);

template <typename P, int T>
void print_footprint(const char* name) {
  std::printf("footprint %-22s T=%3d  Workspace %8zu B  Solution %8zu B  problem %6zu B  total %8zu B\n", name, T,
              sizeof(Workspace<P, T>), sizeof(Solution<P, T>), sizeof(P),
              sizeof(Workspace<P, T>) + sizeof(Solution<P, T>) + sizeof(P));
}

}  // namespace

int main(int argc, char** argv) {
  print_footprint<PandaPaperProblem<double>, 50>("PandaPaperProblem");
  print_footprint<PandaPaperProblem<double>, 100>("PandaPaperProblem");
  print_footprint<PandaPaperProblem<double>, 200>("PandaPaperProblem");
  print_footprint<Torque, 50>("PandaTorqueProblem");
  print_footprint<Torque, 100>("PandaTorqueProblem");
  print_footprint<Torque, 200>("PandaTorqueProblem");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
