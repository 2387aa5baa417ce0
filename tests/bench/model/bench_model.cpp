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

#include <array>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "kdl_panda.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dual.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

// ---- the previous aba_derivatives / rnea_derivatives (commit 5fe44ab), kept here only as the same-run
// baseline of the rewrite in derivatives.hpp (ABA, then the world-frame recursion with 6x6 B products
// and alpha/beta recomputed per (j, k), then CRBA + Cholesky + 7 solves for M^-1).
namespace old_impl {
using namespace retro::model;
using retro::Mat;
using retro::Vec;
using retro::Vec3;
using retro::Mat3;
using retro::all_finite;
template <typename S>
inline ModelStatus old_rnea_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                    const In<JointVec<S>>& qd, const In<JointVec<S>>& qdd,
                                    Mat<S, kJoints, kJoints>& dtau_dq, Mat<S, kJoints, kJoints>& dtau_dqd) noexcept {
  static_assert(std::is_floating_point_v<S>, "derivatives need a floating-point model scalar");
  using V6 = retro::model::detail::V6<S>;
  using M6 = retro::model::detail::M6<S>;
  if (!all_finite(q) || !all_finite(qd) || !all_finite(qdd)) {
    dtau_dq.setZero();
    dtau_dqd.setZero();
    return ModelStatus::non_finite_input;
  }
  retro::model::forward_kinematics(model, data, q);
  auto& w = data.derivative.analytic;
  V6 v_prev = V6::Zero();
  V6 a_prev = V6::Zero();
  a_prev.template tail<3>() = -model.gravity;
  for (int k = 0; k < kJoints; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const Mat3<S>& r = data.frame_rotation[i + 1];
    const Vec3<S>& p = data.frame_position[i + 1];
    V6 axis;
    axis.template head<3>() = r.col(2);
    axis.template tail<3>() = p.cross(Vec3<S>(r.col(2)));
    const V6 psi_dot = retro::model::detail::motion_cross(v_prev, axis);
    const V6 psi_ddot = retro::model::detail::motion_cross(a_prev, axis) + retro::model::detail::motion_cross(v_prev, psi_dot);
    w.axis[i] = axis;
    w.axis_dot[i] = psi_dot;
    w.axis_ddot[i] = psi_ddot;
    const V6 v = v_prev + axis * qd(k);
    const V6 a = a_prev + axis * qdd(k) + psi_dot * qd(k);
    // Body inertia in the base frame about the base origin.
    const BodyInertia<S>& b = model.body[i];
    const Vec3<S> rh = r * b.h;
    const Mat3<S> rir = r * b.inertia_origin * r.transpose();
    const S diag = S(2) * rh.dot(p) + b.mass * p.dot(p);
    Mat3<S> iw = rir - p * rh.transpose() - rh * p.transpose() - b.mass * (p * p.transpose());
    iw.diagonal().array() += diag;
    const Vec3<S> hw = rh + b.mass * p;
    M6 inertia;
    const Mat3<S> hx = retro::model::detail::skew(hw);
    inertia.template block<3, 3>(0, 0) = iw;
    inertia.template block<3, 3>(0, 3) = hx;
    inertia.template block<3, 3>(3, 0) = hx.transpose();
    inertia.template block<3, 3>(3, 3) = b.mass * Mat3<S>::Identity();
    const V6 h = inertia * v;
    const V6 f = inertia * a + retro::model::detail::force_cross(v, h);
    // B = -(A + A^T), A = I [v x],  [v x] = [[wx, 0], [vx, wx]].
    M6 vx = M6::Zero();
    const Mat3<S> wxm = retro::model::detail::skew(Vec3<S>(v.template head<3>()));
    vx.template block<3, 3>(0, 0) = wxm;
    vx.template block<3, 3>(3, 3) = wxm;
    vx.template block<3, 3>(3, 0) = retro::model::detail::skew(Vec3<S>(v.template tail<3>()));
    M6 amat;
    amat.noalias() = inertia * vx;
    w.inertia_c[i] = inertia;
    w.b_c[i] = -(amat + amat.transpose());
    w.momentum_c[i] = h;
    w.force_c[i] = f;
    v_prev = v;
    a_prev = a;
  }
  for (int k = kJoints - 2; k >= 0; --k) {
    const auto i = static_cast<std::size_t>(k);
    w.inertia_c[i] += w.inertia_c[i + 1];
    w.b_c[i] += w.b_c[i + 1];
    w.momentum_c[i] += w.momentum_c[i + 1];
    w.force_c[i] += w.force_c[i + 1];
  }
  for (int k = 0; k < kJoints; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const V6& sk = w.axis[i];
    const V6& pd = w.axis_dot[i];
    const V6& pdd = w.axis_ddot[i];
    // j < k: one 6-vector per k.
    const V6 yq = retro::model::detail::force_cross(sk, w.force_c[i]) + w.inertia_c[i] * pdd +
                  retro::model::detail::force_cross(pd, w.momentum_c[i]) + w.b_c[i] * pd;
    const V6 yqd = S(2) * (w.inertia_c[i] * pd) + w.b_c[i] * sk + retro::model::detail::force_cross(sk, w.momentum_c[i]);
    for (int j = 0; j < k; ++j) {
      const V6& sj = w.axis[static_cast<std::size_t>(j)];
      dtau_dq(j, k) = sj.dot(yq);
      dtau_dqd(j, k) = sj.dot(yqd);
    }
    // j >= k
    for (int j = k; j < kJoints; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const V6& sj = w.axis[jj];
      const V6 alpha = w.inertia_c[jj] * sj;  // I^C symmetric: S_j . I^C x = alpha . x
      const V6 beta = w.b_c[jj] * sj;         // B^C symmetric
      const V6& hc = w.momentum_c[jj];
      dtau_dq(j, k) = alpha.dot(pdd) + retro::model::detail::motion_cross(sj, pd).dot(hc) + beta.dot(pd);
      dtau_dqd(j, k) = S(2) * alpha.dot(pd) + beta.dot(sk) + retro::model::detail::motion_cross(sj, sk).dot(hc);
    }
  }
  return ModelStatus::ok;
}

template <typename S>
inline ModelStatus old_aba_derivatives(const ArmModel<S>& model, ArmData<S>& data, const In<JointVec<S>>& q,
                                   const In<JointVec<S>>& qd, const In<JointVec<S>>& tau, Mat<S, kJoints, kJoints>& dqdd_dq,
                                   Mat<S, kJoints, kJoints>& dqdd_dqd, Mat<S, kJoints, kJoints>& dqdd_dtau) noexcept {
  static_assert(std::is_floating_point_v<S>, "derivatives need a floating-point model scalar");
  auto fail = [&](ModelStatus st) {
    dqdd_dq.setZero();
    dqdd_dqd.setZero();
    dqdd_dtau.setZero();
    return st;
  };
  JointVec<S> qdd;
  ModelStatus st = retro::model::aba(model, data, q, qd, tau, qdd);
  if (st != ModelStatus::ok) return fail(st);
  auto& ws = data.derivative;
  st = old_rnea_derivatives(model, data, q, qd, qdd, ws.dtau_dq, ws.dtau_dqd);
  if (st != ModelStatus::ok) return fail(st);
  st = retro::model::mass_matrix_cholesky(model, data, q, data.mass_matrix_cholesky_factor);
  if (st != ModelStatus::ok) return fail(st);
  const Mat<S, kJoints, kJoints>& l = data.mass_matrix_cholesky_factor;
  ws.minv.setIdentity();
  retro::model::cholesky_solve_in_place(l, ws.minv);
  // Symmetrise M^{-1} (the two triangular solves leave rounding-level asymmetry).
  for (int i = 0; i < kJoints; ++i)
    for (int j = i + 1; j < kJoints; ++j) {
      const S m = S(0.5) * (ws.minv(i, j) + ws.minv(j, i));
      ws.minv(i, j) = m;
      ws.minv(j, i) = m;
    }
  dqdd_dtau = ws.minv;
  dqdd_dq.noalias() = -ws.minv * ws.dtau_dq;
  dqdd_dqd.noalias() = -ws.minv * ws.dtau_dqd;
  return ModelStatus::ok;
}
}  // namespace old_impl

namespace {

using namespace retro::model;
using retro::Mat;
using retro::Vec;
using JV = JointVec<double>;
using M7 = Mat<double, 7, 7>;

constexpr int kStates = 64;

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
      } else if (!median_.count(name)) {
        single_[name] = r.GetAdjustedCPUTime();
      }
    }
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
        {"ABA derivatives (shipped: one base-frame recursion, M from it, one Cholesky)", "ours_aba_derivatives", ""},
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
    std::fflush(stdout);
  }

 private:
  std::map<std::string, double> median_, single_;
};

}  // namespace

BENCHMARK(ours_fk)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_fk)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_jacobian)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_jacobian)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_jdot_qd)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_jdot_qd)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_rnea)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_rnea)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_gravity)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_gravity)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_coriolis)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_coriolis)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_mass_matrix)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_mass_matrix)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_aba)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_forward_dynamics_crba)->Unit(benchmark::kNanosecond);
BENCHMARK(kdl_forward_dynamics)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_friction)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_aba_derivatives)->Unit(benchmark::kNanosecond);
BENCHMARK(alt_aba_derivatives_all_dual)->Unit(benchmark::kNanosecond);
BENCHMARK(alt_aba_derivatives_finite_difference)->Unit(benchmark::kNanosecond);
BENCHMARK(old_aba_derivatives)->Unit(benchmark::kNanosecond);
BENCHMARK(ours_rnea_derivatives)->Unit(benchmark::kNanosecond);
BENCHMARK(old_rnea_derivatives)->Unit(benchmark::kNanosecond);
BENCHMARK(alt_rnea_derivatives_dual)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_plain, 7)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_noalias, 7)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_lazy, 7)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_plain, 6)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_noalias, 6)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_lazy, 6)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_plain, 3)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_noalias, 3)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(product_lazy, 3)->Unit(benchmark::kNanosecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
