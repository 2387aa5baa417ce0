// The acceleration clamp and the joint request (joint_request.hpp) against closed forms: exact
// constant-acceleration integration, the jerk-limited ramp, the critically damped response
// e(t) = e0 (1 + w t) exp(-w t), a reference that is followed exactly, and the properties the controller
// relies on (no overshoot of a large step under saturation, limits kept, NaN -> braking, no allocation).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "retro/control/joint_request.hpp"
#include "retro_test/allocation_counter.hpp"

namespace {

using retro::control::clamp_acceleration_command;
using retro::control::command_joint_request;
using retro::control::CommandLimits;
using retro::control::CommandLimitStatus;
using retro::control::CommandState;
using retro::control::JointRequest;
using JV = retro::Vec<double, 7>;
constexpr double kDt = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

JV mid(const CommandLimits<double>& l) { return 0.5 * (l.q_min + l.q_max); }

// A constant admissible acceleration from rest: after k ticks q = q0 + a (k dt)^2 / 2, qd = a k dt
// (exact for the double integrator), and the status is ok once the jerk ramp is behind.
TEST(JointRequest, ConstantAccelerationIntegratesExactly) {
  auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  const JV q0 = c.q;
  JV a;
  a << 1.0, -0.5, 0.25, 2.0, -1.0, 0.5, 3.0;  // rad/s^2, below every acceleration limit
  c.qdd = a;                                  // already at that acceleration: the jerk limit is inactive
  JV out;
  for (int k = 1; k <= 200; ++k) {
    ASSERT_EQ(clamp_acceleration_command(l, kDt, a, c, out), CommandLimitStatus::ok);
    const double t = k * kDt;
    for (int i = 0; i < 7; ++i) {
      ASSERT_NEAR(out(i), q0(i) + 0.5 * a(i) * t * t, 1e-13);
      ASSERT_NEAR(c.qd(i), a(i) * t, 1e-13);
      ASSERT_EQ(c.qdd(i), a(i));
    }
  }
}

// From rest, an acceleration step far above the limits: qdd_k = k J dt until qdd_max, then qdd_max.
TEST(JointRequest, AccelerationStepFollowsJerkThenAccelerationLimit) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  JV out;
  const JV request = JV::Constant(1000.0);
  for (int k = 1; k <= 10; ++k) {
    EXPECT_EQ(clamp_acceleration_command(l, kDt, request, c, out), CommandLimitStatus::clamped);
    for (int i = 0; i < 7; ++i) EXPECT_NEAR(c.qdd(i), std::min(k * l.jerk_max(i) * kDt, l.qdd_max(i)), 1e-9);
  }
}

// Random requests, including NaN and huge values: every output stays within the position, velocity
// and (away from the position limits) acceleration and jerk limits, and finite.
TEST(JointRequest, RandomAccelerationRequestsStayAdmissible) {
  const auto l = retro::control::panda_command_limits<double>();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CommandState<double> c;
  c.q = mid(l);
  JV out;
  for (int k = 0; k < 20000; ++k) {
    JV request;
    for (int i = 0; i < 7; ++i) request(i) = 40.0 * u(rng);
    if (k % 997 == 0) request(k % 7) = kNaN;
    if (k % 1301 == 0) request(3) = 1e308;
    const CommandState<double> before = c;
    ASSERT_NE(clamp_acceleration_command(l, kDt, request, c, out), CommandLimitStatus::invalid_limits);
    ASSERT_TRUE(retro::all_finite(out) && retro::all_finite(c.qd) && retro::all_finite(c.qdd));
    for (int i = 0; i < 7; ++i) {
      ASSERT_LE(c.q(i), l.q_max(i));
      ASSERT_GE(c.q(i), l.q_min(i));
      ASSERT_LE(std::abs(c.qd(i)), l.qd_max(i) + 1e-12);
      const double margin = std::min(l.q_max(i) - c.q(i), c.q(i) - l.q_min(i));
      if (margin > 0.4) {
        ASSERT_LE(std::abs(c.qdd(i)), l.qdd_max(i) * (1 + 1e-12));
        ASSERT_LE(std::abs(c.qdd(i) - before.qdd(i)) / kDt, l.jerk_max(i) * (1 + 1e-9))
            << "k " << k << " joint " << i << " req " << request(i) << " qd " << before.qd(i) << " -> " << c.qd(i)
            << " qdd " << before.qdd(i) << " -> " << c.qdd(i) << " q " << c.q(i);
      }
    }
  }
}

// Full speed toward a position limit: stops at or before it, and gets there.
TEST(JointRequest, StopsBeforePositionLimit) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  JV out;
  double max_q0 = c.q(0);
  for (int k = 0; k < 5000; ++k) {
    (void)clamp_acceleration_command(l, kDt, l.qdd_max, c, out);
    max_q0 = std::max(max_q0, c.q(0));
  }
  EXPECT_LE(max_q0, l.q_max(0));
  EXPECT_GT(c.q(0), l.q_max(0) - 0.01);
  EXPECT_LT(std::abs(c.qd(0)), 0.2);
}

// NaN (the safe stop's request): decelerates to standstill, finite throughout.
TEST(JointRequest, NaNRequestBrakesToStandstill) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  c.qd.setConstant(1.5);
  JV out;
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(clamp_acceleration_command(l, kDt, JV::Constant(kNaN).eval(), c, out),
              CommandLimitStatus::non_finite_input);
    ASSERT_TRUE(retro::all_finite(out));
  }
  EXPECT_LT(c.qd.cwiseAbs().maxCoeff(), 1e-9);
  // invalid limits or period: the previous command, nothing else
  auto bad = l;
  bad.qdd_max(1) = -1.0;
  const JV q_before = c.q;
  EXPECT_EQ(clamp_acceleration_command(bad, kDt, JV::Zero().eval(), c, out), CommandLimitStatus::invalid_limits);
  EXPECT_EQ(out, q_before);
  EXPECT_EQ(clamp_acceleration_command(l, 0.0, JV::Zero().eval(), c, out), CommandLimitStatus::invalid_limits);
  EXPECT_EQ(out, q_before);
}

// A small step of the hold target (no limit active): the critically damped closed form
// e(t) = e0 (1 + w t) exp(-w t), to within the O(w dt) discretisation of the 1 kHz integration.
TEST(JointRequest, SmallStepIsCriticallyDampedClosedForm) {
  const auto l = retro::control::panda_command_limits<double>();
  const double w = 20.0;
  CommandState<double> c;
  c.q = mid(l);
  const double e0 = 1e-4;  // rad: w^2 e0 = 0.04 rad/s^2, far inside every limit
  const JointRequest<double> hold = JointRequest<double>::hold(c.q + JV::Constant(e0));
  JV out;
  double worst = 0.0;
  for (int k = 1; k <= 500; ++k) {
    ASSERT_EQ(command_joint_request(hold, l, kDt, w, c, out), CommandLimitStatus::ok);
    const double t = k * kDt;
    const double e_closed = e0 * (1.0 + w * t) * std::exp(-w * t);
    worst = std::max(worst, std::abs((hold.q(0) - c.q(0)) - e_closed));
  }
  EXPECT_LT(worst, 0.03 * e0) << "largest deviation from the closed form";
  for (int i = 0; i < 7; ++i) EXPECT_GT(hold.q(i) - c.q(i), 0.0) << "critically damped: no overshoot";
}

// A large step (1 rad): the velocity and acceleration limits are active, and the saturated position
// loop still lands without overshoot and comes to rest at the target.
TEST(JointRequest, LargeStepLandsWithoutOvershoot) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  const JV target = c.q + JV::Constant(1.0);
  const JointRequest<double> hold = JointRequest<double>::hold(target);
  JV out;
  double max_over = -1.0;
  for (int k = 0; k < 4000; ++k) {
    (void)command_joint_request(hold, l, kDt, 20.0, c, out);
    for (int i = 0; i < 7; ++i) max_over = std::max(max_over, c.q(i) - target(i));
  }
  EXPECT_LT(max_over, 1e-6) << "overshoot (rad)";
  EXPECT_LT((c.q - target).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(c.qd.cwiseAbs().maxCoeff(), 1e-6);
}

// A reference with consistent (q, qd, qdd) that the command state starts on: a quintic rest-to-rest
// move, sampled at the tick times, is followed with no limit active. The only mismatch is that the
// acceleration is held over a tick while the reference's changes: a lag of dt/2 in acceleration, whose
// steady error under the PD is e = j dt / (2 w^2), with the quintic's largest jerk j = 60 d / D^3
// = 18 rad/s^3: 2.25e-5 rad.
TEST(JointRequest, ConsistentReferenceIsFollowed) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  const JV q0 = c.q;
  const JV d = JV::Constant(0.3);  // rad
  const double D = 1.0;            // s
  JV out;
  double worst = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const double f = k * kDt / D;
    const double p = f * f * f * (10 - 15 * f + 6 * f * f);
    const double v = 30 * f * f * (1 - 2 * f + f * f) / D;
    const double a = 60 * f * (1 - 3 * f + 2 * f * f) / (D * D);
    const JointRequest<double> r = JointRequest<double>::reference(q0 + p * d, v * d, a * d);
    worst = std::max(worst, (r.q - c.q).cwiseAbs().maxCoeff());
    ASSERT_EQ(command_joint_request(r, l, kDt, 20.0, c, out), CommandLimitStatus::ok);
  }
  EXPECT_LT(worst, 60.0 * 0.3 * kDt / (2.0 * 20.0 * 20.0)) << "rad";
}

TEST(JointRequest, DoesNotAllocate) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> c;
  c.q = mid(l);
  JV out;
  const JointRequest<double> hold = JointRequest<double>::hold(c.q + JV::Constant(0.1));
  RETRO_EXPECT_NO_ALLOCATION(for (int k = 0; k < 100; ++k) {
    (void)command_joint_request(hold, l, kDt, 20.0, c, out);
    (void)clamp_acceleration_command(l, kDt, JV::Ones().eval(), c, out);
  });
}

}  // namespace
