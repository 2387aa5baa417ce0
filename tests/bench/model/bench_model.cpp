// Arm model benchmarks (Google Benchmark). Each algorithm runs beside Orocos KDL's equivalent in the same
// process; at the end a table prints median CPU ns per call (CPU time, not wall time: the shared build
// machine is oversubscribed) and the ratio KDL / retro (higher = we are faster).
// Also timed: the three ways to get forward-dynamics derivatives (the choice documented in docs/model.md)
// and Eigen product forms (plain =, noalias, lazyProduct) at the sizes the model uses.
//
//   build/tests/bench/model/bench_model --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "kdl_panda.hpp"
#include "old_derivatives.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dual.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"


namespace {

using namespace retro::model;
using retro::Mat;
using retro::Vec;
using JV = JointVec<double>;
using M7 = Mat<double, 7, 7>;

constexpr int kStates = 64;

// The least time over the repetitions: on a shared machine contention only ever adds time.
double min_of(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); }

struct States {
  std::array<JV, kStates> q, qd, qdd, tau;
  std::array<KDL::JntArray, kStates> kq, kqd, kqdd;
  States() {
    const auto m = make_panda<double>();
    std::mt19937_64 rng(42);
    for (int s = 0; s < kStates; ++s) {
      const auto k = static_cast<std::size_t>(s);
      for (int i = 0; i < kJoints; ++i) {
        q[k](i) = std::uniform_real_distribution<double>(m.q_min(i), m.q_max(i))(rng);
        qd[k](i) = std::uniform_real_distribution<double>(-m.qd_max(i), m.qd_max(i))(rng);
        qdd[k](i) = std::uniform_real_distribution<double>(-m.qdd_max(i), m.qdd_max(i))(rng);
        tau[k](i) = std::uniform_real_distribution<double>(-m.tau_max(i), m.tau_max(i))(rng) * 0.3;
      }
      kq[k] = retro::test::to_kdl(q[k]);
      kqd[k] = retro::test::to_kdl(qd[k]);
      kqdd[k] = retro::test::to_kdl(qdd[k]);
    }
  }
};

const States& states() {
  static const States s;
  return s;
}
const ArmModel<double>& model() {
  static const ArmModel<double> m = make_panda<double>();
  return m;
}
ArmData<double>& data() {
  static auto d = std::make_unique<ArmData<double>>();
  return *d;
}
const KDL::Chain& chain() {
  static const KDL::Chain c = retro::test::make_kdl_panda();
  return c;
}

#define STATE_LOOP                            \
  std::size_t k = 0;                          \
  const States& st = states();                \
  for (auto _ : state)                        \
    for (bool once = true; once; once = false, k = (k + 1) % kStates)

// ---- forward kinematics
void ours_fk(benchmark::State& state) {
  STATE_LOOP {
    forward_kinematics(model(), data(), st.q[k]);
    benchmark::DoNotOptimize(data().tcp_position.data());
  }
}
void kdl_fk(benchmark::State& state) {
  KDL::ChainFkSolverPos_recursive fk(chain());
  KDL::Frame f;
  STATE_LOOP {
    fk.JntToCart(st.kq[k], f);
    benchmark::DoNotOptimize(&f);
  }
}
// ---- Jacobian
void ours_jacobian(benchmark::State& state) {
  Mat<double, 6, 7> j;
  STATE_LOOP {
    tcp_jacobian(model(), data(), st.q[k], j);
    benchmark::DoNotOptimize(j.data());
  }
}
void kdl_jacobian(benchmark::State& state) {
  KDL::ChainJntToJacSolver s(chain());
  KDL::Jacobian j(7);
  STATE_LOOP {
    s.JntToJac(st.kq[k], j);
    benchmark::DoNotOptimize(&j);
  }
}
// ---- Jdot qd
void ours_jdot_qd(benchmark::State& state) {
  Vec<double, 6> a;
  STATE_LOOP {
    tcp_jacobian_dot_times_qd(model(), data(), st.q[k], st.qd[k], a);
    benchmark::DoNotOptimize(a.data());
  }
}
void kdl_jdot_qd(benchmark::State& state) {
  KDL::ChainJntToJacDotSolver s(chain());
  KDL::Twist t;
  STATE_LOOP {
    KDL::JntArrayVel v(st.kq[k], st.kqd[k]);
    s.JntToJacDot(v, t);
    benchmark::DoNotOptimize(&t);
  }
}
// ---- RNEA
void ours_rnea(benchmark::State& state) {
  JV tau;
  STATE_LOOP {
    rnea(model(), data(), st.q[k], st.qd[k], st.qdd[k], tau);
    benchmark::DoNotOptimize(tau.data());
  }
}
void kdl_rnea(benchmark::State& state) {
  KDL::ChainIdSolver_RNE s(chain(), KDL::Vector(0, 0, -9.81));
  KDL::JntArray tau(7);
  KDL::Wrenches w(chain().getNrOfSegments(), KDL::Wrench::Zero());
  STATE_LOOP {
    s.CartToJnt(st.kq[k], st.kqd[k], st.kqdd[k], w, tau);
    benchmark::DoNotOptimize(&tau);
  }
}
// ---- gravity
void ours_gravity(benchmark::State& state) {
  JV g;
  STATE_LOOP {
    gravity_torque(model(), data(), st.q[k], g);
    benchmark::DoNotOptimize(g.data());
  }
}
void kdl_gravity(benchmark::State& state) {
  KDL::ChainDynParam s(chain(), KDL::Vector(0, 0, -9.81));
  KDL::JntArray g(7);
  STATE_LOOP {
    s.JntToGravity(st.kq[k], g);
    benchmark::DoNotOptimize(&g);
  }
}
// ---- Coriolis
void ours_coriolis(benchmark::State& state) {
  JV c;
  STATE_LOOP {
    coriolis_torque(model(), data(), st.q[k], st.qd[k], c);
    benchmark::DoNotOptimize(c.data());
  }
}
void kdl_coriolis(benchmark::State& state) {
  KDL::ChainDynParam s(chain(), KDL::Vector(0, 0, -9.81));
  KDL::JntArray c(7);
  STATE_LOOP {
    s.JntToCoriolis(st.kq[k], st.kqd[k], c);
    benchmark::DoNotOptimize(&c);
  }
}
// ---- mass matrix
void ours_mass_matrix(benchmark::State& state) {
  M7 m;
  STATE_LOOP {
    crba(model(), data(), st.q[k], m);
    benchmark::DoNotOptimize(m.data());
  }
}
void kdl_mass_matrix(benchmark::State& state) {
  KDL::ChainDynParam s(chain(), KDL::Vector(0, 0, -9.81));
  KDL::JntSpaceInertiaMatrix m(7);
  STATE_LOOP {
    s.JntToMass(st.kq[k], m);
    benchmark::DoNotOptimize(&m);
  }
}
// ---- forward dynamics (KDL's equivalent solves with the mass matrix: ChainFdSolver_RNE)
void ours_aba(benchmark::State& state) {
  JV qdd;
  STATE_LOOP {
    aba(model(), data(), st.q[k], st.qd[k], st.tau[k], qdd);
    benchmark::DoNotOptimize(qdd.data());
  }
}
void ours_forward_dynamics_crba(benchmark::State& state) {
  JV qdd;
  STATE_LOOP {
    forward_dynamics_crba(model(), data(), st.q[k], st.qd[k], st.tau[k], qdd);
    benchmark::DoNotOptimize(qdd.data());
  }
}
// KDL's ChainFdSolver_RNE crashes on a chain with fixed segments (KDL 1.5.1), so KDL's forward dynamics is
// assembled the way KDL users do it: ChainDynParam M, C qd, g, then Eigen's LLT solve.
void kdl_forward_dynamics(benchmark::State& state) {
  KDL::ChainDynParam s(chain(), KDL::Vector(0, 0, -9.81));
  KDL::JntSpaceInertiaMatrix m(7);
  KDL::JntArray c(7), g(7);
  JV qdd;
  STATE_LOOP {
    s.JntToMass(st.kq[k], m);
    s.JntToCoriolis(st.kq[k], st.kqd[k], c);
    s.JntToGravity(st.kq[k], g);
    const M7 mm = m.data;
    qdd = mm.llt().solve(JV(st.tau[k] - c.data - g.data));
    benchmark::DoNotOptimize(qdd.data());
  }
}
// ---- friction
void ours_friction(benchmark::State& state) {
  JV f;
  STATE_LOOP {
    friction_torque(model(), st.qd[k], f);
    benchmark::DoNotOptimize(f.data());
  }
}
// ---- derivatives: the shipped method and the alternatives it was chosen against
void ours_aba_derivatives(benchmark::State& state) {
  M7 a, b, c;
  STATE_LOOP {
    aba_derivatives(model(), data(), st.q[k], st.qd[k], st.tau[k], a, b, c);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
    benchmark::DoNotOptimize(c.data());
  }
}
void ours_rnea_derivatives(benchmark::State& state) {
  M7 a, b;
  STATE_LOOP {
    rnea_derivatives(model(), data(), st.q[k], st.qd[k], st.qdd[k], a, b);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
  }
}
// Baseline: the previous implementation (old_impl above), same run.
void old_aba_derivatives(benchmark::State& state) {
  M7 a, b, c;
  STATE_LOOP {
    old_impl::old_aba_derivatives(model(), data(), st.q[k], st.qd[k], st.tau[k], a, b, c);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
    benchmark::DoNotOptimize(c.data());
  }
}
void old_rnea_derivatives(benchmark::State& state) {
  M7 a, b;
  STATE_LOOP {
    old_impl::old_rnea_derivatives(model(), data(), st.q[k], st.qd[k], st.qdd[k], a, b);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
  }
}
// Alternative: forward-mode dual numbers through the RNEA kernel (instead of the analytic formulas).
void alt_rnea_derivatives_dual(benchmark::State& state) {
  M7 a, b;
  STATE_LOOP {
    rnea_derivatives_dual(model(), data(), st.q[k], st.qd[k], st.qdd[k], a, b);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
  }
}
// Alternative A: ABA itself in 14-direction dual numbers (model cast to dual once, outside the loop).
void alt_aba_derivatives_all_dual(benchmark::State& state) {
  using D = Dual<double, kDerivativeDirections>;
  static const ArmModel<D> dm = model_cast<D>(model());
  static auto dd = std::make_unique<ArmData<D>>();
  JointVec<D> q, qd, tau, qdd;
  M7 a, b, c;
  STATE_LOOP {
    for (int i = 0; i < kJoints; ++i) {
      q(i) = D::variable(st.q[k](i), i);
      qd(i) = D::variable(st.qd[k](i), kJoints + i);
      tau(i) = D(st.tau[k](i));
    }
    aba(dm, *dd, q, qd, tau, qdd);
    for (int i = 0; i < kJoints; ++i)
      for (int j = 0; j < kJoints; ++j) {
        a(i, j) = qdd(i).v(j);
        b(i, j) = qdd(i).v(kJoints + j);
      }
    // d qdd / d tau = M^-1 still needs the factorisation
    mass_matrix_cholesky(model(), data(), st.q[k], data().mass_matrix_cholesky_factor);
    c.setIdentity();
    cholesky_solve_in_place(data().mass_matrix_cholesky_factor, c);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
    benchmark::DoNotOptimize(c.data());
  }
}
// Alternative B: central finite differences of ABA (21 directions x 2 evaluations).
void alt_aba_derivatives_finite_difference(benchmark::State& state) {
  M7 a, b, c;
  const double h = 1e-6;
  STATE_LOOP {
    JV qp, qm, r1, r2;
    for (int j = 0; j < kJoints; ++j) {
      qp = st.q[k];
      qm = st.q[k];
      qp(j) += h;
      qm(j) -= h;
      aba(model(), data(), qp, st.qd[k], st.tau[k], r1);
      aba(model(), data(), qm, st.qd[k], st.tau[k], r2);
      a.col(j) = (r1 - r2) / (2 * h);
      qp = st.qd[k];
      qm = st.qd[k];
      qp(j) += h;
      qm(j) -= h;
      aba(model(), data(), st.q[k], qp, st.tau[k], r1);
      aba(model(), data(), st.q[k], qm, st.tau[k], r2);
      b.col(j) = (r1 - r2) / (2 * h);
      qp = st.tau[k];
      qm = st.tau[k];
      qp(j) += h;
      qm(j) -= h;
      aba(model(), data(), st.q[k], st.qd[k], qp, r1);
      aba(model(), data(), st.q[k], st.qd[k], qm, r2);
      c.col(j) = (r1 - r2) / (2 * h);
    }
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
    benchmark::DoNotOptimize(c.data());
  }
}
// ---- Eigen product forms at the model's sizes
template <int N>
void product_plain(benchmark::State& state) {
  Mat<double, N, N> a = Mat<double, N, N>::Random(), b = Mat<double, N, N>::Random(), c;
  for (auto _ : state) {
    c = a * b;
    benchmark::DoNotOptimize(c.data());
    a(0, 0) += 1e-9;
  }
}
template <int N>
void product_noalias(benchmark::State& state) {
  Mat<double, N, N> a = Mat<double, N, N>::Random(), b = Mat<double, N, N>::Random(), c;
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    a(0, 0) += 1e-9;
  }
}
template <int N>
void product_lazy(benchmark::State& state) {
  Mat<double, N, N> a = Mat<double, N, N>::Random(), b = Mat<double, N, N>::Random(), c;
  for (auto _ : state) {
    c = a.lazyProduct(b);
    benchmark::DoNotOptimize(c.data());
    a(0, 0) += 1e-9;
  }
}

// Collects the median (or single-run) time of every benchmark, then prints the comparison table.
class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.error_occurred) continue;
      const std::string name = r.run_name.function_name;
      if (r.run_type == Run::RT_Aggregate) {
        if (r.aggregate_name == "median") median_[name] = r.GetAdjustedCPUTime();
        if (r.aggregate_name == "min") min_[name] = r.GetAdjustedCPUTime();
      } else if (!median_.count(name)) {
        single_[name] = r.GetAdjustedCPUTime();
      }
    }
  }
  double get_min(const std::string& n) const {
    if (auto it = min_.find(n); it != min_.end()) return it->second;
    return get(n);
  }
  double get(const std::string& n) const {
    if (auto it = median_.find(n); it != median_.end()) return it->second;
    if (auto it = single_.find(n); it != single_.end()) return it->second;
    return -1;
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    struct Row {
      const char* what;
      const char* ours;
      const char* kdl;
    };
    const Row rows[] = {
        {"forward kinematics", "ours_fk", "kdl_fk"},
        {"TCP Jacobian", "ours_jacobian", "kdl_jacobian"},
        {"Jdot qd", "ours_jdot_qd", "kdl_jdot_qd"},
        {"RNEA", "ours_rnea", "kdl_rnea"},
        {"gravity", "ours_gravity", "kdl_gravity"},
        {"Coriolis C qd", "ours_coriolis", "kdl_coriolis"},
        {"mass matrix (CRBA)", "ours_mass_matrix", "kdl_mass_matrix"},
        {"forward dynamics (ABA) vs KDL M, C, g + LLT", "ours_aba", "kdl_forward_dynamics"},
        {"forward dynamics (CRBA + Cholesky) vs the same", "ours_forward_dynamics_crba", "kdl_forward_dynamics"},
        {"friction", "ours_friction", ""},
        {"ABA derivatives (shipped: base-frame recursion at qdd = 0, CRBA, one Cholesky, qdd terms)", "ours_aba_derivatives", ""},
        {"ABA derivatives, previous (ABA + analytic RNEA derivatives + CRBA + 7 solves)", "old_aba_derivatives", ""},
        {"ABA derivatives, alt: all-dual ABA", "alt_aba_derivatives_all_dual", ""},
        {"ABA derivatives, alt: central differences", "alt_aba_derivatives_finite_difference", ""},
        {"RNEA derivatives (shipped: analytic)", "ours_rnea_derivatives", ""},
        {"RNEA derivatives, previous analytic", "old_rnea_derivatives", ""},
        {"RNEA derivatives, alt: 14-direction dual numbers", "alt_rnea_derivatives_dual", ""},
        {"7x7 product: c = a * b", "product_plain<7>", ""},
        {"7x7 product: c.noalias() = a * b", "product_noalias<7>", ""},
        {"7x7 product: c = a.lazyProduct(b)", "product_lazy<7>", ""},
        {"6x6 product: c = a * b", "product_plain<6>", ""},
        {"6x6 product: c.noalias() = a * b", "product_noalias<6>", ""},
        {"6x6 product: c = a.lazyProduct(b)", "product_lazy<6>", ""},
        {"3x3 product: c = a * b", "product_plain<3>", ""},
        {"3x3 product: c.noalias() = a * b", "product_noalias<3>", ""},
        {"3x3 product: c = a.lazyProduct(b)", "product_lazy<3>", ""},
    };
    std::printf("\n| algorithm | retro ns | KDL ns | KDL / retro |\n|---|---:|---:|---:|\n");
    for (const Row& row : rows) {
      const double o = get(row.ours);
      if (o < 0) continue;
      const double k = row.kdl[0] != '\0' ? get(row.kdl) : -1;
      if (k > 0)
        std::printf("| %s | %.0f | %.0f | %.2f |\n", row.what, o, k, k / o);
      else
        std::printf("| %s | %.0f | - | - |\n", row.what, o);
    }
    // Reference problem 2 side by side: Pinocchio 3.7.0 rebuilt on this machine class (AMD EPYC, 2 cores,
    // GCC 12.2, Eigen 3.4.0, one thread on CPU 1), compiled with -O3 -march=native and with -O2 -mavx2
    // -mfma (shared/benchmarks/reference-problems.md, "Side by side, 2026-12-21"). Outside figures, not
    // run here; the ratio uses the least time of this run's repetitions.
    struct Peer {
      const char* what;
      const char* ours;
      double native;
      double avx2;
    };
    const Peer peers[] = {
        {"FK + TCP placement", "ours_fk", 292, 340},
        {"TCP Jacobian", "ours_jacobian", 431, 425},
        {"RNEA", "ours_rnea", 829, 839},
        {"mass matrix (retro: full symmetric M)", "ours_mass_matrix", 484, 1245},
        {"gravity", "ours_gravity", 543, 512},
        {"ABA", "ours_aba", 1785, 2034},
        {"RNEA derivatives", "ours_rnea_derivatives", 3007, 3347},
        {"ABA derivatives", "ours_aba_derivatives", 3994, 4513},
    };
    std::printf("\nReference problem 2 against Pinocchio side by side (outside figures; retro: least of this run's "
                "repetitions):\n| algorithm | retro ns | Pinocchio -march=native ns | Pinocchio -mavx2 -mfma ns | "
                "native / retro | 1.5x ahead |\n|---|---:|---:|---:|---:|---|\n");
    for (const Peer& p : peers) {
      const double o = get_min(p.ours);
      if (o <= 0) continue;
      std::printf("| %s | %.0f | %.0f | %.0f | %.2f | %s |\n", p.what, o, p.native, p.avx2, p.native / o,
                  p.native / o >= 1.5 ? "yes" : "no");
    }
    std::fflush(stdout);
  }

 private:
  std::map<std::string, double> median_, single_, min_;
};

}  // namespace

BENCHMARK(ours_fk)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_fk)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_jacobian)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_jacobian)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_jdot_qd)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_jdot_qd)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_rnea)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_rnea)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_gravity)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_gravity)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_coriolis)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_coriolis)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_mass_matrix)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_mass_matrix)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_aba)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_forward_dynamics_crba)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(kdl_forward_dynamics)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_friction)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_aba_derivatives)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(alt_aba_derivatives_all_dual)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(alt_aba_derivatives_finite_difference)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(old_aba_derivatives)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(ours_rnea_derivatives)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(old_rnea_derivatives)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK(alt_rnea_derivatives_dual)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_plain, 7)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_noalias, 7)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_lazy, 7)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_plain, 6)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_noalias, 6)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_lazy, 6)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_plain, 3)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_noalias, 3)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);
BENCHMARK_TEMPLATE(product_lazy, 3)->Unit(benchmark::kNanosecond)->ComputeStatistics("min", min_of);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
