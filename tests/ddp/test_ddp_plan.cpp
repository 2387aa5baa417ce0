// End to end: `retro plan` runs the solver from the command line and prints one JSON object. The
// printed controls are re-integrated here (paper form: q' = q + dt u, then forward kinematics) and must
// reproduce the printed TCP error; bad arguments give exit status 1 and a message naming the argument.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace {

struct ToolRun {
  int status;
  std::string out;
};
ToolRun run(const std::string& args) {
  const std::string cmd = std::string(RETRO_TOOL_PATH) + " plan " + args + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (f != nullptr && std::fgets(buf.data(), static_cast<int>(buf.size()), f) != nullptr) out += buf.data();
  const int rc = f != nullptr ? pclose(f) : -1;
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, out};
}

TEST(DdpPlanTool, PaperFormPlanReachesTargetAndIsConsistent) {
  const ToolRun r = run("--form paper --target 0.5,0.2,0.45 --horizon-s 1.0");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "converged");
  ASSERT_EQ(j["controls"].size(), 50u);
  auto model = retro::model::make_panda<double>();
  retro::model::ArmData<double> data;
  retro::model::JointVec<double> q = retro::model::panda_home<double>();
  const double dt = j["dt_s"];
  EXPECT_DOUBLE_EQ(dt, 1.0 / 50);
  for (const auto& u : j["controls"]) {
    ASSERT_EQ(u.size(), 7u);
    for (int i = 0; i < 7; ++i) {
      const double v = u[static_cast<std::size_t>(i)];
      EXPECT_LE(std::abs(v), model.qd_max(i));
      q(i) += dt * v;
    }
  }
  (void)retro::model::forward_kinematics(model, data, q);
  const double err = (data.tcp_position - retro::Vec3<double>(0.5, 0.2, 0.45)).norm();
  EXPECT_NEAR(err, double(j["tcp_error_m"]), 1e-9);
  EXPECT_LT(err, 0.02);
  EXPECT_GT(double(j["solve_us"]), 0.0);
}

TEST(DdpPlanTool, TorqueFormWithWarmStart) {
  const ToolRun r = run("--form torque --target 0.55,0.05,0.5 --horizon-s 0.5 --warm-from 0.6,0,0.5");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "converged");
  EXPECT_EQ(j["warm_from_status"], "converged");
  EXPECT_EQ(j["controls"].size(), 50u);
  EXPECT_LT(double(j["tcp_error_m"]), 0.05);
}

TEST(DdpPlanTool, BadArgumentsAreNamed) {
  ToolRun r = run("--form banana --target 0.5,0,0.5 --horizon-s 1");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--form"), std::string::npos) << r.out;
  r = run("--form paper --target 0.5,0 --horizon-s 1");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--target"), std::string::npos) << r.out;
  r = run("--form paper --target 0.5,0,0.5 --horizon-s -1");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--horizon-s"), std::string::npos) << r.out;
  r = run("--form paper --target 0.5,0,nan --horizon-s 1");
  EXPECT_EQ(r.status, 1);
}

}  // namespace
