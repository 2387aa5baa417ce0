// The arm model against Orocos KDL (independent implementation, same public parameter table), at 1000
// random configurations, velocities and accelerations within the Panda's limits.
#include <gtest/gtest.h>

#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "kdl_panda.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace {

using namespace retro::model;
using retro::Mat;
using retro::Vec;
using retro::Vec3;
using JV = JointVec<double>;

constexpr int kSamples = 1000;
constexpr double kTol = 1e-10;  // relative, or absolute below 1

// |a - b| <= tol * max(1, |b|)
::testing::AssertionResult close(double a, double b, double tol = kTol) {
  if (std::abs(a - b) <= tol * std::max(1.0, std::abs(b))) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " vs KDL " << b << " (diff " << (a - b) << ")";
}

struct Sample {
  JV q, qd, qdd;
};

class Sampler {
 public:
  explicit Sampler(const ArmModel<double>& m, unsigned seed) : m_(m), rng_(seed) {}
  Sample next() {
    Sample s;
    for (int i = 0; i < kJoints; ++i) {
      s.q(i) = std::uniform_real_distribution<double>(m_.q_min(i), m_.q_max(i))(rng_);
      s.qd(i) = std::uniform_real_distribution<double>(-m_.qd_max(i), m_.qd_max(i))(rng_);
      s.qdd(i) = std::uniform_real_distribution<double>(-m_.qdd_max(i), m_.qdd_max(i))(rng_);
    }
    return s;
  }

 private:
  const ArmModel<double>& m_;
  std::mt19937_64 rng_;
};

struct Kdl {
  KDL::Chain chain;
  KDL::ChainFkSolverPos_recursive fk;
  KDL::ChainJntToJacSolver jac;
  KDL::ChainJntToJacDotSolver jacdot;
  KDL::ChainIdSolver_RNE id;
  KDL::ChainDynParam dyn;
  explicit Kdl(const retro::test::KdlPayload& p = {})
      : chain(retro::test::make_kdl_panda(p)),
        fk(chain),
        jac(chain),
        jacdot(chain),
        id(chain, KDL::Vector(0, 0, -9.81)),
        dyn(chain, KDL::Vector(0, 0, -9.81)) {}
};

TEST(ModelVsKdl, ChainHasSevenJoints) {
  Kdl kdl;
  EXPECT_EQ(kdl.chain.getNrOfJoints(), 7u);
}

TEST(ModelVsKdl, AllFramesTcpPoseAndSphereCentres) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  Kdl kdl;
  Sampler sampler(model, 1);
  for (int n = 0; n < kSamples; ++n) {
    const Sample s = sampler.next();
    ASSERT_EQ(forward_kinematics(model, data, s.q), ModelStatus::ok);
    const KDL::JntArray q = retro::test::to_kdl(s.q);
    for (int f = 1; f < kFrames; ++f) {
      KDL::Frame frame;
      ASSERT_GE(kdl.fk.JntToCart(q, frame, retro::test::kdl_segment_count_for_frame(f)), 0);
      for (int r = 0; r < 3; ++r) {
        ASSERT_TRUE(close(data.frame_position[static_cast<std::size_t>(f)](r), frame.p(r))) << "frame " << f;
        for (int c = 0; c < 3; ++c)
          ASSERT_TRUE(close(data.frame_rotation[static_cast<std::size_t>(f)](r, c), frame.M(r, c))) << "frame " << f;
      }
    }
    KDL::Frame tcp;
    ASSERT_GE(kdl.fk.JntToCart(q, tcp), 0);
    for (int r = 0; r < 3; ++r) {
      ASSERT_TRUE(close(data.tcp_position(r), tcp.p(r)));
      for (int c = 0; c < 3; ++c) ASSERT_TRUE(close(data.tcp_rotation(r, c), tcp.M(r, c)));
    }
    // Sphere centres: KDL frame of the sphere's link applied to the centre.
    std::array<Vec3<double>, kLinkSpheres> centres;
    link_sphere_centers(model, data, centres);
    for (int k = 0; k < kLinkSpheres; ++k) {
      const auto& sp = model.link_spheres[static_cast<std::size_t>(k)];
      KDL::Frame frame = KDL::Frame::Identity();
      if (sp.link > 0) {
        ASSERT_GE(kdl.fk.JntToCart(q, frame, retro::test::kdl_segment_count_for_frame(sp.link)), 0);
      }
      const KDL::Vector c = frame * KDL::Vector(sp.center(0), sp.center(1), sp.center(2));
      for (int r = 0; r < 3; ++r) ASSERT_TRUE(close(centres[static_cast<std::size_t>(k)](r), c(r)));
    }
  }
}

TEST(ModelVsKdl, TcpJacobianAndJdotQd) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  Kdl kdl;
  Sampler sampler(model, 2);
  for (int n = 0; n < kSamples; ++n) {
    const Sample s = sampler.next();
    Mat<double, 6, 7> j;
    ASSERT_EQ(tcp_jacobian(model, data, s.q, j), ModelStatus::ok);
    KDL::Jacobian jk(7);
    ASSERT_GE(kdl.jac.JntToJac(retro::test::to_kdl(s.q), jk), 0);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 7; ++c) ASSERT_TRUE(close(j(r, c), jk(static_cast<unsigned>(r), static_cast<unsigned>(c))));
    Mat<double, 3, 7> jp;
    ASSERT_EQ(tcp_position_jacobian(model, data, s.q, jp), ModelStatus::ok);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 7; ++c) ASSERT_TRUE(close(jp(r, c), jk(static_cast<unsigned>(r), static_cast<unsigned>(c))));
    // Jdot qd: KDL's ChainJntToJacDotSolver (hybrid representation = our base-frame geometric Jacobian).
    Vec<double, 6> jdqd;
    ASSERT_EQ(tcp_jacobian_dot_times_qd(model, data, s.q, s.qd, jdqd), ModelStatus::ok);
    KDL::JntArrayVel qv(retro::test::to_kdl(s.q), retro::test::to_kdl(s.qd));
    KDL::Twist t;
    ASSERT_GE(kdl.jacdot.JntToJacDot(qv, t), 0);
    for (int r = 0; r < 3; ++r) {
      ASSERT_TRUE(close(jdqd(r), t.vel(r)));
      ASSERT_TRUE(close(jdqd(3 + r), t.rot(r)));
    }
  }
}

TEST(ModelVsKdl, RneaGravityCoriolisMassMatrix) {
  const auto model = make_panda<double>();
  ArmData<double> data;
  Kdl kdl;
  Sampler sampler(model, 3);
  for (int n = 0; n < kSamples; ++n) {
    const Sample s = sampler.next();
    const KDL::JntArray q = retro::test::to_kdl(s.q), qd = retro::test::to_kdl(s.qd), qdd = retro::test::to_kdl(s.qdd);
    JV tau, g, c;
    ASSERT_EQ(rnea(model, data, s.q, s.qd, s.qdd, tau), ModelStatus::ok);
    ASSERT_EQ(gravity_torque(model, data, s.q, g), ModelStatus::ok);
    ASSERT_EQ(coriolis_torque(model, data, s.q, s.qd, c), ModelStatus::ok);
    Mat<double, 7, 7> m;
    ASSERT_EQ(crba(model, data, s.q, m), ModelStatus::ok);
    KDL::JntArray tk(7), gk(7), ck(7);
    KDL::Wrenches no_external(kdl.chain.getNrOfSegments(), KDL::Wrench::Zero());
    ASSERT_GE(kdl.id.CartToJnt(q, qd, qdd, no_external, tk), 0);
    ASSERT_GE(kdl.dyn.JntToGravity(q, gk), 0);
    ASSERT_GE(kdl.dyn.JntToCoriolis(q, qd, ck), 0);
    KDL::JntSpaceInertiaMatrix mk(7);
    ASSERT_GE(kdl.dyn.JntToMass(q, mk), 0);
    for (int i = 0; i < 7; ++i) {
      const auto u = static_cast<unsigned>(i);
      ASSERT_TRUE(close(tau(i), tk(u))) << "rnea joint " << i;
      ASSERT_TRUE(close(g(i), gk(u))) << "gravity joint " << i;
      ASSERT_TRUE(close(c(i), ck(u))) << "coriolis joint " << i;
      for (int k = 0; k < 7; ++k) ASSERT_TRUE(close(m(i, k), mk(u, static_cast<unsigned>(k)))) << i << "," << k;
    }
  }
}

TEST(ModelVsKdl, PayloadVariantsMatch) {
  retro::test::KdlPayload heavy;
  heavy.mass = 1.5;
  heavy.com[0] = 0.02;
  heavy.com[1] = -0.01;
  heavy.com[2] = 0.05;
  heavy.inertia[0] = 0.004;
  heavy.inertia[1] = 0.005;
  heavy.inertia[2] = 0.003;
  heavy.inertia[3] = 0.0005;
  retro::test::KdlPayload none;
  none.mass = 0.0;
  for (const auto& kp : {heavy, none}) {
    Payload<double> p;
    p.mass = kp.mass;
    p.com = Vec3<double>(kp.com[0], kp.com[1], kp.com[2]);
    p.inertia_com << kp.inertia[0], kp.inertia[3], kp.inertia[4], kp.inertia[3], kp.inertia[1], kp.inertia[5],
        kp.inertia[4], kp.inertia[5], kp.inertia[2];
    const auto model = make_panda<double>(p);
    ArmData<double> data;
    Kdl kdl(kp);
    Sampler sampler(model, 4);
    for (int n = 0; n < 100; ++n) {
      const Sample s = sampler.next();
      JV tau;
      ASSERT_EQ(rnea(model, data, s.q, s.qd, s.qdd, tau), ModelStatus::ok);
      KDL::JntArray tk(7);
      KDL::Wrenches no_external(kdl.chain.getNrOfSegments(), KDL::Wrench::Zero());
      ASSERT_GE(kdl.id.CartToJnt(retro::test::to_kdl(s.q), retro::test::to_kdl(s.qd), retro::test::to_kdl(s.qdd),
                                 no_external, tk),
                0);
      for (int i = 0; i < 7; ++i) ASSERT_TRUE(close(tau(i), tk(static_cast<unsigned>(i)))) << "payload " << kp.mass;
    }
  }
}

}  // namespace
