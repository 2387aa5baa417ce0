// Properties of the arm model that need no outside library: ABA inverts RNEA, the mass matrix is SPD,
// every derivative matches central finite differences, energy is conserved along an RK4-integrated
// trajectory, the algorithms never allocate and repeat bit-identically, bad input gives a status and
// finite zeros, and the `retro model` command prints what the library computes.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"
#include "retro_test/allocation_counter.hpp"
#include "retro_test/bit_hash.hpp"

// Defined in model_strict_instantiation.cpp (compiled with -fno-exceptions -fno-rtti and strict warnings).
double model_strict_instantiation_checksum();

namespace {

using namespace retro::model;
using retro::Mat;
using retro::Vec;
using retro::Vec3;
using JV = JointVec<double>;
using M7 = Mat<double, 7, 7>;

struct State {
  JV q, qd, x;  // x: a third vector (qdd or tau)
};

State random_state(const ArmModel<double>& m, std::mt19937_64& rng, double tau_scale = 1.0) {
  State s;
  for (int i = 0; i < kJoints; ++i) {
    s.q(i) = std::uniform_real_distribution<double>(m.q_min(i), m.q_max(i))(rng);
    s.qd(i) = std::uniform_real_distribution<double>(-m.qd_max(i), m.qd_max(i))(rng);
    s.x(i) = tau_scale * std::uniform_real_distribution<double>(-m.tau_max(i), m.tau_max(i))(rng);
  }
  return s;
}

double rel_err(double a, double b) { return std::abs(a - b) / std::max(1.0, std::abs(b)); }
template <typename A, typename B>
double max_rel_err(const A& a, const B& b) {
  double e = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) e = std::max(e, rel_err(a(i, j), b(i, j)));
  return e;
}

TEST(ModelProperties, AbaInvertsRneaAndMatchesCholeskySolve) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  std::mt19937_64 rng(11);
  for (int n = 0; n < 1000; ++n) {
    const State s = random_state(model, rng);
    JV qdd, tau, qdd2;
    ASSERT_EQ(aba(model, data, s.q, s.qd, s.x, qdd), ModelStatus::ok);
    ASSERT_EQ(rnea(model, data, s.q, s.qd, qdd, tau), ModelStatus::ok);
    ASSERT_LT(max_rel_err(tau, s.x), 1e-10);
    ASSERT_EQ(forward_dynamics_crba(model, data, s.q, s.qd, s.x, qdd2), ModelStatus::ok);
    ASSERT_LT(max_rel_err(qdd2, qdd), 1e-10);
    // and the other way round: ABA(RNEA(qdd)) = qdd
    JV qdd_in = s.x / 10.0, tau2, back;
    ASSERT_EQ(rnea(model, data, s.q, s.qd, qdd_in, tau2), ModelStatus::ok);
    ASSERT_EQ(aba(model, data, s.q, s.qd, tau2, back), ModelStatus::ok);
    ASSERT_LT(max_rel_err(back, qdd_in), 1e-10);
  }
}

TEST(ModelProperties, MassMatrixSymmetricPositiveDefiniteAndCholesky) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  std::mt19937_64 rng(12);
  for (int n = 0; n < 1000; ++n) {
    const State s = random_state(model, rng);
    M7 m, l;
    ASSERT_EQ(crba(model, data, s.q, m), ModelStatus::ok);
    EXPECT_EQ(m, m.transpose());
    Eigen::SelfAdjointEigenSolver<M7> eig(m);
    ASSERT_GT(eig.eigenvalues().minCoeff(), 1e-4);
    ASSERT_EQ(mass_matrix_cholesky(model, data, s.q, l), ModelStatus::ok);
    ASSERT_LT(max_rel_err(M7(l * l.transpose()), m), 1e-13);
    // M qdd + C qd + g = RNEA (ties CRBA to RNEA)
    JV tau, c, g;
    rnea(model, data, s.q, s.qd, s.x, tau);
    coriolis_torque(model, data, s.q, s.qd, c);
    gravity_torque(model, data, s.q, g);
    ASSERT_LT(max_rel_err(JV(m * s.x + c + g), tau), 1e-10);
  }
}

// Central finite differences of f: R^7 -> R^R (column j = d f / d x_j).
template <int R, typename F>
Mat<double, R, 7> central_difference(const JV& x, double h, F&& f) {
  Mat<double, R, 7> d;
  for (int j = 0; j < 7; ++j) {
    JV xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    d.col(j) = (f(xp) - f(xm)) / (2 * h);
  }
  return d;
}

TEST(ModelDerivatives, AbaDerivativesMatchCentralDifferences) {
  const auto model = make_panda<double>();
  ArmData<double> data, fd_data;
  std::mt19937_64 rng(13);
  const double h = 1e-5;
  for (int n = 0; n < 200; ++n) {
    const State s = random_state(model, rng, 0.3);
    M7 dq, dqd, dtau;
    ASSERT_EQ(aba_derivatives(model, data, s.q, s.qd, s.x, dq, dqd, dtau), ModelStatus::ok);
    auto qdd_of = [&](const JV& q, const JV& qd, const JV& tau) {
      JV qdd;
      aba(model, fd_data, q, qd, tau, qdd);
      return qdd;
    };
    const auto fq = central_difference<7>(s.q, h, [&](const JV& q) { return qdd_of(q, s.qd, s.x); });
    const auto fqd = central_difference<7>(s.qd, h, [&](const JV& qd) { return qdd_of(s.q, qd, s.x); });
    const auto ftau = central_difference<7>(s.x, h, [&](const JV& tau) { return qdd_of(s.q, s.qd, tau); });
    ASSERT_LT(max_rel_err(dq, fq), 1e-6) << "d qdd / d q at sample " << n;
    ASSERT_LT(max_rel_err(dqd, fqd), 1e-6) << "d qdd / d qd at sample " << n;
    ASSERT_LT(max_rel_err(dtau, ftau), 1e-6) << "d qdd / d tau at sample " << n;
  }
}

TEST(ModelDerivatives, AbaDerivativesAgreeWithRneaDerivativesAndMassMatrix) {
  // aba_derivatives adds the qdd terms after its qdd = 0 pass; rnea_derivatives takes qdd directly. At
  // qdd = aba(q, qd, tau) the two must satisfy M d qdd / d x = -d tau / d x, d qdd / d tau = M^-1, and
  // aba_derivatives leaves exactly the M and L of mass_matrix_cholesky.
  const auto model = make_panda<double>();
  ArmData<double> data, ref;
  std::mt19937_64 rng(20);
  for (int n = 0; n < 1000; ++n) {
    const State s = random_state(model, rng, 0.3);
    M7 dq, dqd, dtau, m, l, rq, rqd;
    JV qdd;
    ASSERT_EQ(aba_derivatives(model, data, s.q, s.qd, s.x, dq, dqd, dtau), ModelStatus::ok);
    ASSERT_EQ(crba(model, ref, s.q, m), ModelStatus::ok);
    ASSERT_EQ(mass_matrix_cholesky(model, ref, s.q, l), ModelStatus::ok);
    EXPECT_EQ(data.mass_matrix, m);
    EXPECT_EQ(data.mass_matrix_cholesky_factor, l);
    EXPECT_EQ(dtau, dtau.transpose());
    ASSERT_LT(max_rel_err(M7(dtau * m), M7::Identity()), 1e-10);
    ASSERT_EQ(aba(model, ref, s.q, s.qd, s.x, qdd), ModelStatus::ok);
    ASSERT_EQ(rnea_derivatives(model, ref, s.q, s.qd, qdd, rq, rqd), ModelStatus::ok);
    ASSERT_LT(max_rel_err(M7(-m * dq), rq), 1e-10) << "sample " << n;
    ASSERT_LT(max_rel_err(M7(-m * dqd), rqd), 1e-10) << "sample " << n;
  }
}

TEST(ModelDerivatives, RneaDerivativesMatchCentralDifferences) {
  const auto model = make_panda<double>();
  ArmData<double> data, fd_data;
  std::mt19937_64 rng(14);
  const double h = 1e-5;
  for (int n = 0; n < 200; ++n) {
    const State s = random_state(model, rng);
    const JV qdd = s.x / 10.0;
    M7 dq, dqd;
    ASSERT_EQ(rnea_derivatives(model, data, s.q, s.qd, qdd, dq, dqd), ModelStatus::ok);
    auto tau_of = [&](const JV& q, const JV& qd) {
      JV tau;
      rnea(model, fd_data, q, qd, qdd, tau);
      return tau;
    };
    ASSERT_LT(max_rel_err(dq, central_difference<7>(s.q, h, [&](const JV& q) { return tau_of(q, s.qd); })), 1e-6);
    ASSERT_LT(max_rel_err(dqd, central_difference<7>(s.qd, h, [&](const JV& qd) { return tau_of(s.q, qd); })), 1e-6);
  }
}

TEST(ModelDerivatives, AnalyticRneaDerivativesMatchDualNumbers) {
  // Two independent routes to the same partials: the closed-form recursion and forward-mode AD.
  const auto model = make_panda<double>();
  ArmData<double> data;
  std::mt19937_64 rng(19);
  for (int n = 0; n < 1000; ++n) {
    const State s = random_state(model, rng);
    const JV qdd = s.x / 5.0;
    M7 a, b, c, d;
    ASSERT_EQ(rnea_derivatives(model, data, s.q, s.qd, qdd, a, b), ModelStatus::ok);
    ASSERT_EQ(rnea_derivatives_dual(model, data, s.q, s.qd, qdd, c, d), ModelStatus::ok);
    ASSERT_LT(max_rel_err(a, c), 1e-10);
    ASSERT_LT(max_rel_err(b, d), 1e-10);
  }
}

TEST(ModelDerivatives, KinematicDerivativesMatchCentralDifferences) {
  const auto model = make_panda<double>();
  ArmData<double> data, fd_data;
  std::mt19937_64 rng(15);
  const double h = 1e-6;
  for (int n = 0; n < 200; ++n) {
    const State s = random_state(model, rng);
    // d tcp_position / d q
    Mat<double, 3, 7> jp;
    ASSERT_EQ(tcp_position_jacobian(model, data, s.q, jp), ModelStatus::ok);
    const auto fp = central_difference<3>(s.q, h, [&](const JV& q) {
      forward_kinematics(model, fd_data, q);
      return Vec3<double>(fd_data.tcp_position);
    });
    ASSERT_LT(max_rel_err(jp, fp), 1e-6);
    // angular rows of J: dR/dq_j R^T = [w_j]x
    Mat<double, 6, 7> j;
    ASSERT_EQ(tcp_jacobian(model, data, s.q, j), ModelStatus::ok);
    for (int c = 0; c < 7; ++c) {
      JV qp = s.q, qm = s.q;
      qp(c) += h;
      qm(c) -= h;
      forward_kinematics(model, fd_data, qp);
      const Mat<double, 3, 3> rp = fd_data.tcp_rotation;
      forward_kinematics(model, fd_data, qm);
      const Mat<double, 3, 3> w = (rp - fd_data.tcp_rotation) / (2 * h) * data.tcp_rotation.transpose();
      const Vec3<double> wv(w(2, 1), w(0, 2), w(1, 0));
      for (int r = 0; r < 3; ++r) ASSERT_LT(rel_err(j(3 + r, c), wv(r)), 1e-6);
    }
    // Jdot qd = d/dt (J qd) along q(t) = q + t qd
    Vec<double, 6> jdqd;
    ASSERT_EQ(tcp_jacobian_dot_times_qd(model, data, s.q, s.qd, jdqd), ModelStatus::ok);
    Mat<double, 6, 7> jpl, jmi;
    tcp_jacobian(model, fd_data, JV(s.q + h * s.qd), jpl);
    tcp_jacobian(model, fd_data, JV(s.q - h * s.qd), jmi);
    const Vec<double, 6> fd = (jpl - jmi) * s.qd / (2 * h);
    ASSERT_LT(max_rel_err(jdqd, fd), 1e-6);
    // point Jacobian of a sphere centre
    forward_kinematics(model, data, s.q);
    const auto& sp = model.link_spheres[5];
    Mat<double, 3, 7> jpt;
    ASSERT_EQ(point_jacobian(model, data, sp.link, sp.center, jpt), ModelStatus::ok);
    const auto fpt = central_difference<3>(s.q, h, [&](const JV& q) {
      forward_kinematics(model, fd_data, q);
      std::array<Vec3<double>, kLinkSpheres> c;
      link_sphere_centers(model, fd_data, c);
      return c[5];
    });
    ASSERT_LT(max_rel_err(jpt, fpt), 1e-6);
  }
}

TEST(ModelDerivatives, FrictionClosedFormAndDerivative) {
  const auto model = make_panda<double>();
  JV tf, dtf, zero = JV::Zero();
  ASSERT_EQ(friction_torque(model, zero, tf), ModelStatus::ok);
  EXPECT_LT(tf.cwiseAbs().maxCoeff(), 1e-15);  // tau_f(0) = 0 by construction
  std::mt19937_64 rng(16);
  for (int n = 0; n < 200; ++n) {
    const State s = random_state(model, rng);
    ASSERT_EQ(friction_torque(model, s.qd, tf), ModelStatus::ok);
    ASSERT_EQ(friction_torque_derivative(model, s.qd, dtf), ModelStatus::ok);
    for (int i = 0; i < 7; ++i) {
      const double p1 = panda::kFriction[i][0], p2 = panda::kFriction[i][1], p3 = panda::kFriction[i][2];
      const double expect = p1 / (1 + std::exp(-p2 * (s.qd(i) + p3))) - p1 / (1 + std::exp(-p2 * p3));
      ASSERT_NEAR(tf(i), expect, 1e-14);
      EXPECT_GT(dtf(i), 0.0);  // strictly increasing in qd
      JV p = s.qd, m = s.qd, fp, fm;
      p(i) += 1e-6;
      m(i) -= 1e-6;
      friction_torque(model, p, fp);
      friction_torque(model, m, fm);
      ASSERT_LT(rel_err(dtf(i), (fp(i) - fm(i)) / 2e-6), 1e-6);
    }
  }
  // saturation: huge speeds stay finite
  const JV huge = JV::Constant(1e6);
  ASSERT_EQ(friction_torque(model, JV(-huge), tf), ModelStatus::ok);
  EXPECT_TRUE(retro::all_finite(tf));
  ASSERT_EQ(friction_torque_derivative(model, huge, dtf), ModelStatus::ok);
  EXPECT_TRUE(retro::all_finite(dtf));
}

// RK4 on x = (q, qd), qdd = aba(q, qd, 0): total energy stays constant.
TEST(ModelProperties, EnergyConservedWithZeroTorqueAndFriction) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  JV q = panda_home<double>();
  JV qd;
  qd << 0.5, -0.4, 0.6, 0.3, -0.8, 0.7, 1.0;
  const JV zero = JV::Zero();
  auto energy = [&](const JV& qq, const JV& vv) {
    double ke = 0, pe = 0;
    kinetic_energy(model, data, qq, vv, ke);
    potential_energy(model, data, qq, pe);
    return ke + pe;
  };
  auto accel = [&](const JV& qq, const JV& vv) {
    JV a;
    aba(model, data, qq, vv, zero, a);
    return a;
  };
  const double e0 = energy(q, qd);
  double ke0 = 0;
  kinetic_energy(model, data, q, qd, ke0);
  const double dt = 2e-4;
  const int steps = 5000;  // 1 s of free fall and swing
  double max_dev = 0, max_q_change = 0;
  for (int k = 0; k < steps; ++k) {
    const JV k1v = accel(q, qd), k1q = qd;
    const JV k2q = qd + 0.5 * dt * k1v, k2v = accel(q + 0.5 * dt * k1q, k2q);
    const JV k3q = qd + 0.5 * dt * k2v, k3v = accel(q + 0.5 * dt * k2q, k3q);
    const JV k4q = qd + dt * k3v, k4v = accel(q + dt * k3q, k4q);
    const JV q_new = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q);
    qd += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    max_q_change = std::max(max_q_change, (q_new - panda_home<double>()).cwiseAbs().maxCoeff());
    q = q_new;
    max_dev = std::max(max_dev, std::abs(energy(q, qd) - e0));
  }
  EXPECT_GT(max_q_change, 0.5);  // the arm really moved (falls under gravity)
  EXPECT_LT(max_dev, 1e-7 * std::max(1.0, std::abs(e0) + ke0)) << "energy drift " << max_dev << " J";
  // Adding friction must dissipate: a few steps of friction-ful motion lose energy.
  JV q2 = panda_home<double>(), qd2 = JV::Constant(1.0);
  const double e_start = energy(q2, qd2);
  for (int k = 0; k < 2000; ++k) {
    JV tf, a;
    friction_torque(model, qd2, tf);
    aba(model, data, q2, qd2, JV(-tf), a);
    q2 += dt * qd2 + 0.5 * dt * dt * a;
    qd2 += dt * a;
  }
  EXPECT_LT(energy(q2, qd2), e_start);
}

template <typename F>
std::uint64_t hash_of(F&& f) {
  retro::test::BitHash h;
  f(h);
  return h.value();
}

TEST(ModelProperties, AllocationFreeAndBitIdentical) {
  const auto model = make_panda<double>();
  std::mt19937_64 rng(17);
  const State s = random_state(model, rng);
  auto run_all = [&](ArmData<double>& data, retro::test::BitHash& h) {
    Mat<double, 6, 7> j;
    Mat<double, 3, 7> jp, jpt;
    Vec<double, 6> jd;
    JV tau, g, c, qdd, qdd2, tf, dtf;
    M7 m, l, a, b, t;
    std::array<Vec3<double>, kLinkSpheres> centres;
    double ke = 0, pe = 0;
    forward_kinematics(model, data, s.q);
    link_sphere_centers(model, data, centres);
    point_jacobian(model, data, 4, Vec3<double>(0.01, 0.02, 0.03), jpt);
    tcp_jacobian(model, data, s.q, j);
    tcp_position_jacobian(model, data, s.q, jp);
    tcp_jacobian_dot_times_qd(model, data, s.q, s.qd, jd);
    rnea(model, data, s.q, s.qd, s.x, tau);
    gravity_torque(model, data, s.q, g);
    coriolis_torque(model, data, s.q, s.qd, c);
    crba(model, data, s.q, m);
    mass_matrix_cholesky(model, data, s.q, l);
    aba(model, data, s.q, s.qd, s.x, qdd);
    forward_dynamics_crba(model, data, s.q, s.qd, s.x, qdd2);
    friction_torque(model, s.qd, tf);
    friction_torque_derivative(model, s.qd, dtf);
    aba_derivatives(model, data, s.q, s.qd, s.x, a, b, t);
    h.add(a);
    h.add(b);
    rnea_derivatives(model, data, s.q, s.qd, s.x, a, b);
    h.add(a);
    h.add(b);
    rnea_derivatives_dual(model, data, s.q, s.qd, s.x, a, b);
    kinetic_energy(model, data, s.q, s.qd, ke);
    potential_energy(model, data, s.q, pe);
    h.add(data.tcp_position);
    h.add(data.tcp_rotation);
    for (const auto& cc : centres) h.add(cc);
    h.add(jpt);
    h.add(j);
    h.add(jp);
    h.add(jd);
    h.add(tau);
    h.add(g);
    h.add(c);
    h.add(m);
    h.add(l);
    h.add(qdd);
    h.add(qdd2);
    h.add(tf);
    h.add(dtf);
    h.add(a);
    h.add(b);
    h.add(t);
    h.add(ke);
    h.add(pe);
  };
  auto data1 = std::make_unique<ArmData<double>>();
  auto data2 = std::make_unique<ArmData<double>>();
  retro::test::BitHash h1, h2, h3;
  RETRO_EXPECT_NO_ALLOCATION(run_all(*data1, h1));
  run_all(*data1, h2);  // same workspace again
  run_all(*data2, h3);  // a fresh workspace
  EXPECT_EQ(h1.value(), h2.value());
  EXPECT_EQ(h1.value(), h3.value());
}

TEST(ModelProperties, NonFiniteInputGivesStatusAndFiniteZeros) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  JV bad = panda_home<double>();
  bad(3) = std::numeric_limits<double>::quiet_NaN();
  const JV ok = JV::Zero();
  JV out = JV::Constant(5.0);
  EXPECT_EQ(forward_kinematics(model, data, bad), ModelStatus::non_finite_input);
  EXPECT_TRUE(retro::all_finite(data.tcp_position));
  EXPECT_EQ(rnea(model, data, ok, bad, ok, out), ModelStatus::non_finite_input);
  EXPECT_EQ(out, JV::Zero());
  out.setConstant(5.0);
  EXPECT_EQ(aba(model, data, ok, ok, bad, out), ModelStatus::non_finite_input);
  EXPECT_EQ(out, JV::Zero());
  EXPECT_EQ(gravity_torque(model, data, bad, out), ModelStatus::non_finite_input);
  EXPECT_EQ(coriolis_torque(model, data, ok, bad, out), ModelStatus::non_finite_input);
  EXPECT_EQ(friction_torque(model, bad, out), ModelStatus::non_finite_input);
  EXPECT_EQ(out, JV::Zero());
  M7 m = M7::Zero(), a, b, c;
  EXPECT_EQ(crba(model, data, bad, m), ModelStatus::non_finite_input);
  EXPECT_EQ(m, M7::Identity());
  EXPECT_EQ(aba_derivatives(model, data, bad, ok, ok, a, b, c), ModelStatus::non_finite_input);
  EXPECT_EQ(a, M7::Zero());
  EXPECT_EQ(c, M7::Zero());
  a.setOnes();
  b.setOnes();
  c.setOnes();
  EXPECT_EQ(aba_derivatives(model, data, ok, ok, bad, a, b, c), ModelStatus::non_finite_input);  // tau
  EXPECT_EQ(a, M7::Zero());
  EXPECT_EQ(b, M7::Zero());
  EXPECT_EQ(c, M7::Zero());
  a.setOnes();
  b.setOnes();
  EXPECT_EQ(rnea_derivatives(model, data, ok, ok, bad, a, b), ModelStatus::non_finite_input);  // qdd
  EXPECT_EQ(a, M7::Zero());
  EXPECT_EQ(b, M7::Zero());
  Mat<double, 6, 7> j = Mat<double, 6, 7>::Ones();
  EXPECT_EQ(tcp_jacobian(model, data, bad, j), ModelStatus::non_finite_input);
  EXPECT_EQ(j, (Mat<double, 6, 7>::Zero()));
  Mat<double, 3, 7> jp;
  EXPECT_EQ(point_jacobian(model, data, 11, Vec3<double>::Zero(), jp), ModelStatus::bad_link_index);
  EXPECT_EQ(point_jacobian(model, data, -1, Vec3<double>::Zero(), jp), ModelStatus::bad_link_index);
  M7 notspd = M7::Identity(), l;
  notspd(3, 3) = -1;
  EXPECT_EQ(cholesky(notspd, l), ModelStatus::not_positive_definite);
  EXPECT_EQ(l, M7::Identity());
  EXPECT_STREQ(to_string(ModelStatus::non_finite_input), "non_finite_input");
}

TEST(ModelProperties, PandaFactsAndLimits) {
  const auto m = make_panda<double>();
  // The flange frame is link 7 shifted 0.107 m along z; the TCP 0.1034 m further along the hand z.
  ArmData<double> d;
  forward_kinematics(m, d, panda_home<double>());
  EXPECT_NEAR((d.tcp_position - d.flange_position).norm(), 0.1034, 1e-15);
  EXPECT_NEAR((d.flange_position - d.frame_position[7]).norm(), 0.107, 1e-15);
  // Hand frame = flange rotated by -pi/4 about z.
  const Mat<double, 3, 3> rel = d.flange_rotation.transpose() * d.frame_rotation[kHandFrame];
  EXPECT_NEAR(rel(0, 0), std::cos(-std::numbers::pi / 4), 1e-15);
  EXPECT_NEAR(rel(1, 0), std::sin(-std::numbers::pi / 4), 1e-15);
  // Total mass: 7 links + hand + 0.1 kg payload.
  double mass = 0;
  for (const auto& b : m.body) mass += b.mass;
  EXPECT_NEAR(mass, 4.970684 + 0.646926 + 3.228604 + 3.587895 + 1.225946 + 1.666555 + 0.735522 + 0.73 + 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(m.q_max(5), 3.7525);
  EXPECT_DOUBLE_EQ(m.qd_max(4), 2.61);
  EXPECT_DOUBLE_EQ(m.tau_max(3), 87);
  EXPECT_DOUBLE_EQ(m.tau_max(4), 12);
  EXPECT_DOUBLE_EQ(m.jerk_max(6), 10000);
  EXPECT_DOUBLE_EQ(m.dtau_max(0), 1000);
  EXPECT_DOUBLE_EQ(m.gravity(2), -9.81);
  for (const auto& sp : m.link_spheres) {
    EXPECT_GE(sp.link, 0);
    EXPECT_LE(sp.link, kHandFrame);
    EXPECT_GT(sp.radius, 0.0);
  }
  // Holding torque at a configuration where only joint 2 carries the arm: straight arm pointing along
  // +x (q2 = pi/2): g_2 = sum m_i g x_i of every body beyond joint 2 (closed form from the CoMs).
  JV q = JV::Zero();
  q(1) = std::numbers::pi / 2;
  JV g;
  gravity_torque(m, d, q, g);
  forward_kinematics(m, d, q);
  double moment = 0;  // about the joint-2 axis (base -y at q2 = pi/2... use the frame's z)
  const Vec3<double> z2 = d.frame_rotation[2].col(2), o2 = d.frame_position[2];
  for (int i = 1; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i + 1);
    const Vec3<double> c = d.frame_position[k] + d.frame_rotation[k] * m.body[static_cast<std::size_t>(i)].h /
                                                     m.body[static_cast<std::size_t>(i)].mass;
    moment += z2.dot((c - o2).cross(-m.body[static_cast<std::size_t>(i)].mass * m.gravity));
  }
  EXPECT_NEAR(g(1), moment, 1e-10);
}

TEST(ModelProperties, FloatBuildAgreesWithDouble) {
  const auto md = make_panda<double>();
  const auto mf = make_panda<float>();
  ArmData<double> dd;
  ArmData<float> df;
  std::mt19937_64 rng(18);
  for (int n = 0; n < 50; ++n) {
    const State s = random_state(md, rng);
    JV qdd;
    JointVec<float> qddf;
    aba(md, dd, s.q, s.qd, s.x, qdd);
    aba(mf, df, JointVec<float>(s.q.cast<float>()), JointVec<float>(s.qd.cast<float>()),
        JointVec<float>(s.x.cast<float>()), qddf);
    EXPECT_LT((qddf.cast<double>() - qdd).cwiseAbs().maxCoeff(), 1e-3 * std::max(1.0, qdd.cwiseAbs().maxCoeff()));
  }
}

TEST(ModelProperties, StrictFlagsInstantiationRuns) {
  // The whole model instantiated for double and float in a TU built with -fno-exceptions -fno-rtti
  // -Wshadow -Wconversion -Wsign-conversion; the checksum is finite and non-trivial.
  const double c = model_strict_instantiation_checksum();
  EXPECT_TRUE(std::isfinite(c));
  EXPECT_NE(c, 0.0);
}

#ifdef RETRO_TOOL_PATH
std::string run_tool(const std::string& args, int& status) {
  const std::string cmd = std::string(RETRO_TOOL_PATH) + " model " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  if (p == nullptr) {
    status = -1;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int rc = pclose(p);
  status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return out;
}

TEST(ModelTool, PrintsTheLibraryValuesAsJson) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  JV q, qd, tau;
  q << 0.1, -0.5, 0.2, -2.0, 0.3, 1.6, 0.7;
  qd << 0.2, -0.1, 0.3, 0.4, -0.5, 0.6, -0.7;
  tau << 1, 2, 3, 4, 0.5, 0.6, 0.7;
  int status = 0;
  const std::string out = run_tool(
      "--q 0.1,-0.5,0.2,-2.0,0.3,1.6,0.7 --qd 0.2,-0.1,0.3,0.4,-0.5,0.6,-0.7 --tau 1,2,3,4,0.5,0.6,0.7", status);
  ASSERT_EQ(status, 0) << out;
  const auto j = nlohmann::json::parse(out);
  forward_kinematics(model, data, q);
  Mat<double, 6, 7> jac;
  tcp_jacobian(model, data, q, jac);
  M7 m;
  crba(model, data, q, m);
  JV g, c, qdd, tf;
  gravity_torque(model, data, q, g);
  coriolis_torque(model, data, q, qd, c);
  aba(model, data, q, qd, tau, qdd);
  friction_torque(model, qd, tf);
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(j.at("tcp_position")[r].get<double>(), data.tcp_position(r), 1e-12);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(j.at("tcp_rotation")[r][k].get<double>(), data.tcp_rotation(r, k), 1e-12);
  }
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 7; ++k) EXPECT_NEAR(j.at("jacobian")[r][k].get<double>(), jac(r, k), 1e-12);
  for (int r = 0; r < 7; ++r) {
    for (int k = 0; k < 7; ++k) EXPECT_NEAR(j.at("mass_matrix")[r][k].get<double>(), m(r, k), 1e-12);
    EXPECT_NEAR(j.at("gravity")[r].get<double>(), g(r), 1e-12);
    EXPECT_NEAR(j.at("coriolis")[r].get<double>(), c(r), 1e-12);
    EXPECT_NEAR(j.at("qdd")[r].get<double>(), qdd(r), 1e-10);
    EXPECT_NEAR(j.at("friction")[r].get<double>(), tf(r), 1e-12);
  }
}

TEST(ModelTool, OmittedVectorsAreZero) {
  int status = 0;
  const std::string out = run_tool("--q 0,0,0,-1.5,0,1.5,0", status);
  ASSERT_EQ(status, 0) << out;
  const auto j = nlohmann::json::parse(out);
  for (int r = 0; r < 7; ++r) {
    EXPECT_EQ(j.at("coriolis")[r].get<double>(), 0.0);
    EXPECT_EQ(j.at("friction")[r].get<double>(), 0.0);
  }
}

TEST(ModelTool, BadInputExitsOneNamingTheArgument) {
  struct Case {
    const char* args;
    const char* name;
  };
  for (const Case& c : {Case{"--q 1,2,3", "--q"}, Case{"--q 0,0,0,0,0,0,nan", "--q"},
                        Case{"--q 0,0,0,0,0,0,0 --qd 0,0,0,0,0,0,x", "--qd"},
                        Case{"--q 0,0,0,0,0,0,0 --tau 0,0,0,0,0,0,0,0", "--tau"},
                        Case{"--q 0,0,0,0,0,0,inf", "--q"}, Case{"", "--q"}}) {
    int status = 0;
    const std::string out = run_tool(c.args, status);
    EXPECT_EQ(status, 1) << c.args << ": " << out;
    EXPECT_NE(out.find(c.name), std::string::npos) << c.args << ": " << out;
  }
}
#endif

}  // namespace
