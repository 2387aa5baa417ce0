// Command limits: every output satisfies the Panda limits, nothing non-finite ever leaves, and the
// clamps agree with closed forms (a jerk-limited velocity ramp, stopping before a position limit).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "retro/control/command_limits.hpp"
#include "retro_test/allocation_counter.hpp"

namespace {

using retro::control::clamp_position_command;
using retro::control::clamp_torque_command;
using retro::control::clamp_velocity_command;
using retro::control::CommandLimits;
using retro::control::CommandLimitStatus;
using retro::control::CommandState;
using JV = retro::Vec<double, 7>;
constexpr double kDt = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

JV mid(const CommandLimits<double>& l) { return 0.5 * (l.q_min + l.q_max); }

TEST(CommandLimits, PandaLimitsValidAndBrokenOnesRejected) {
  auto l = retro::control::panda_command_limits<double>();
  EXPECT_TRUE(retro::control::validate(l));
  auto bad = l;
  bad.qd_max(2) = kNaN;
  EXPECT_FALSE(retro::control::validate(bad));
  bad = l;
  bad.q_min(0) = bad.q_max(0);
  EXPECT_FALSE(retro::control::validate(bad));
  bad = l;
  bad.dtau_max(6) = 0.0;
  EXPECT_FALSE(retro::control::validate(bad));
  // Invalid limits: the previous command is held, nothing non-finite.
  CommandState<double> prev;
  prev.q = mid(l);
  prev.qd.setConstant(0.1);
  JV out;
  EXPECT_EQ(clamp_velocity_command(bad, kDt, JV::Ones().eval(), prev, out), CommandLimitStatus::invalid_limits);
  EXPECT_EQ(out, JV::Constant(0.1));
  JV tau_prev = JV::Constant(2.0);
  EXPECT_EQ(clamp_torque_command(bad, kDt, JV::Zero().eval(), tau_prev, out), CommandLimitStatus::invalid_limits);
  EXPECT_EQ(out, JV::Constant(2.0));
  EXPECT_EQ(clamp_velocity_command(l, 0.0, JV::Ones().eval(), prev, out), CommandLimitStatus::invalid_limits);
}

TEST(CommandLimits, AdmissibleRequestPassesUnchanged) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> prev;
  prev.q = mid(l);
  JV request = prev.q;
  request(0) += 1e-7;  // tiny step: well inside every derivative limit
  JV out;
  EXPECT_EQ(clamp_position_command(l, kDt, request, prev, out), CommandLimitStatus::ok);
  EXPECT_EQ(out, request);
  JV tau_prev = JV::Zero();
  const JV tau_req = JV::Constant(0.5);
  EXPECT_EQ(clamp_torque_command(l, kDt, tau_req, tau_prev, out), CommandLimitStatus::ok);
  EXPECT_EQ(out, tau_req);
}

// Closed form: from rest, a large velocity step under the jerk limit alone gives qdd_k = k J dt and
// qd_k = J dt^2 k (k + 1) / 2 until the acceleration limit is reached.
TEST(CommandLimits, VelocityStepFollowsJerkLimitedRampClosedForm) {
  auto l = retro::control::panda_command_limits<double>();
  l.qdd_max.setConstant(1000.0);  // the jerk limit alone is active over these 5 ticks
  CommandState<double> prev;
  prev.q = mid(l);
  const JV request = JV::Constant(2.0);
  JV out;
  for (int k = 1; k <= 5; ++k) {
    EXPECT_EQ(clamp_velocity_command(l, kDt, request, prev, out), CommandLimitStatus::clamped);
    for (int i = 0; i < 7; ++i) {
      const double expected = l.jerk_max(i) * kDt * kDt * k * (k + 1) / 2.0;
      EXPECT_NEAR(out(i), expected, 1e-12) << "joint " << i << " tick " << k;
      EXPECT_NEAR(prev.qdd(i), k * l.jerk_max(i) * kDt, 1e-9);
    }
  }
}

// Property: random (sometimes absurd) velocity requests never produce an output outside the limits.
TEST(CommandLimits, RandomVelocityRequestsStayAdmissible) {
  const auto l = retro::control::panda_command_limits<double>();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CommandState<double> prev;
  prev.q = mid(l);
  JV out;
  for (int k = 0; k < 20000; ++k) {
    JV request;
    for (int i = 0; i < 7; ++i) request(i) = 5.0 * u(rng);
    if (k % 997 == 0) request(k % 7) = kNaN;
    if (k % 1301 == 0) request(3) = 1e308;
    const JV before_qd = prev.qd;
    const JV before_qdd = prev.qdd;
    const auto st = clamp_velocity_command(l, kDt, request, prev, out);
    ASSERT_NE(st, CommandLimitStatus::invalid_limits);
    ASSERT_TRUE(retro::all_finite(out));
    for (int i = 0; i < 7; ++i) {
      ASSERT_LE(prev.q(i), l.q_max(i));
      ASSERT_GE(prev.q(i), l.q_min(i));
      ASSERT_LE(std::abs(out(i)), l.qd_max(i) + 1e-12);
      // Far from the position limits (the stopping bound inactive), acceleration and jerk hold too.
      const double margin = std::min(l.q_max(i) - prev.q(i), prev.q(i) - l.q_min(i));
      if (margin > 0.4) {
        ASSERT_LE(std::abs(out(i) - before_qd(i)) / kDt, l.qdd_max(i) * (1 + 1e-9));
        ASSERT_LE(std::abs(prev.qdd(i) - before_qdd(i)) / kDt, l.jerk_max(i) * (1 + 1e-6));
      }
    }
  }
}

// Driving a joint at full speed toward its upper limit: it stops at or before the limit.
TEST(CommandLimits, StopsBeforePositionLimit) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> prev;
  prev.q = mid(l);
  JV out;
  double max_q0 = prev.q(0);
  for (int k = 0; k < 5000; ++k) {
    clamp_velocity_command(l, kDt, l.qd_max, prev, out);
    max_q0 = std::max(max_q0, prev.q(0));
  }
  EXPECT_LE(max_q0, l.q_max(0));
  EXPECT_GT(prev.q(0), l.q_max(0) - 0.01);  // and it gets there
  EXPECT_LT(std::abs(prev.qd(0)), 0.2);     // nearly at rest
}

TEST(CommandLimits, PositionNaNDeceleratesAndStaysFinite) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> prev;
  prev.q = mid(l);
  prev.qd.setConstant(1.0);
  JV out;
  JV req = JV::Constant(kNaN);
  double last_speed = 1.0;
  for (int k = 0; k < 2000; ++k) {
    EXPECT_EQ(clamp_position_command(l, kDt, req, prev, out), CommandLimitStatus::non_finite_input);
    ASSERT_TRUE(retro::all_finite(out));
    last_speed = prev.qd.cwiseAbs().maxCoeff();
  }
  EXPECT_LT(last_speed, 1e-6);  // came to rest
  // A huge finite request does not overflow either.
  req.setConstant(1e308);
  EXPECT_EQ(clamp_position_command(l, kDt, req, prev, out), CommandLimitStatus::clamped);
  EXPECT_TRUE(retro::all_finite(out));
}

TEST(CommandLimits, TorqueRateThenMagnitude) {
  const auto l = retro::control::panda_command_limits<double>();
  JV tau_prev = JV::Zero();
  JV out;
  const JV req = JV::Constant(100.0);
  EXPECT_EQ(clamp_torque_command(l, kDt, req, tau_prev, out), CommandLimitStatus::clamped);
  for (int i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(out(i), l.dtau_max(i) * kDt);  // 1 N m per ms
  for (int k = 0; k < 200; ++k) clamp_torque_command(l, kDt, req, tau_prev, out);
  EXPECT_EQ(out, l.tau_max);
  // NaN: torque ramps toward zero at the rate limit, finite.
  const JV before = out;
  EXPECT_EQ(clamp_torque_command(l, kDt, JV::Constant(kNaN).eval(), tau_prev, out),
            CommandLimitStatus::non_finite_input);
  for (int i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(out(i), before(i) - l.dtau_max(i) * kDt);
  JV bad_prev = JV::Constant(kNaN);
  clamp_torque_command(l, kDt, JV::Zero().eval(), bad_prev, out);
  EXPECT_TRUE(retro::all_finite(out));
}

TEST(CommandLimits, ClampsDoNotAllocate) {
  const auto l = retro::control::panda_command_limits<double>();
  CommandState<double> prev;
  prev.q = mid(l);
  JV out;
  JV tau_prev = JV::Zero();
  RETRO_EXPECT_NO_ALLOCATION(for (int k = 0; k < 100; ++k) {
    clamp_velocity_command(l, kDt, JV::Ones().eval(), prev, out);
    clamp_torque_command(l, kDt, JV::Ones().eval(), tau_prev, out);
  });
}

}  // namespace
