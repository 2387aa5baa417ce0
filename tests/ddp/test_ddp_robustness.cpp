// Robustness campaign (label long: 10^5 solves): random targets (many unreachable or below the
// floor, some NaN), random start configurations inside and outside the joint limits, random control
// limits (box scale 0.1..1), random time steps (5..30 ms), two horizons (T = 5 and 20), both Panda forms.
// Never NaN, always a status, always finite controls inside the (scaled) box.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "panda_fixtures.hpp"
#include "retro_test/draw3.hpp"

namespace {
using namespace retro;
using namespace retro::ddp;
using namespace retro::ddp::testing;

// Robustness: random targets, many unreachable or below the floor, random start configurations inside
// and outside the joint limits. Never NaN, always a status, always finite limit-respecting controls.
template <typename P, int T, typename Make>
void robustness(Make make, int trials, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> tgt(-3.0, 3.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto p = make();
  auto s = std::make_unique<Solver<P, T>>();
  s->settings.max_iterations = 5;
  std::uniform_real_distribution<double> box(0.1, 1.0);
  std::uniform_real_distribution<double> step(0.005, 0.03);
  int statuses[8] = {};
  for (int k = 0; k < trials; ++k) {
    p->cost.target = retro::test::draw3(tgt, g);
    if (k % 97 == 0) p->cost.target.x() = std::numeric_limits<double>::quiet_NaN();
    model::JointVec<double> q0;
    for (int i = 0; i < 7; ++i) {
      const double lo = p->model.q_min(i), hi = p->model.q_max(i);
      q0(i) = lo - 0.5 + (hi - lo + 1.0) * unit(g);  // sometimes outside the limits
    }
    p->cost.w_joint_limit = (k % 2) ? 1.0 : 0.0;
    p->dt = step(g);
    if constexpr (P::NX == 14) {
      p->torque_scale = box(g);
    } else {
      p->velocity_scale = box(g);
    }
    StateOf<P> x0;
    if constexpr (P::NX == 14) {
      x0 = P::initial_state(q0, model::JointVec<double>::Zero());
      cold_start(s->solution, ControlOf<P>::Zero());
    } else {
      x0 = p->initial_state(s->workspace.data, q0);
      cold_start(s->solution, ControlOf<P>::Zero());
    }
    const SolverStatus st = s->solve(*p, x0);
    statuses[static_cast<int>(st)]++;
    ControlOf<P> lo, hi;
    bool ok = true;
    for (int t = 0; t < T; ++t) {
      p->control_bounds(t, lo, hi);
      const auto& u = s->solution.u_bar[static_cast<std::size_t>(t)];
      ok = ok && all_finite(u) && (u.array() >= lo.array()).all() && (u.array() <= hi.array()).all();
      ok = ok && all_finite(s->solution.K[static_cast<std::size_t>(t)]) && all_finite(s->solution.k[static_cast<std::size_t>(t)]);
    }
    for (const auto& x : s->solution.x_bar) ok = ok && all_finite(x);
    ok = ok && std::isfinite(s->solution.cost);
    ASSERT_TRUE(ok) << "trial " << k << " status " << to_string(st);
    if (std::isnan(p->cost.target.x())) {
      EXPECT_EQ(st, SolverStatus::non_finite_input);
    }
  }
  for (int i = 0; i < 8; ++i)
    if (statuses[i]) std::printf("  %s: %d\n", to_string(static_cast<SolverStatus>(i)), statuses[i]);
}

// 30,000 + 10,000 + 40,000 + 20,000 = 10^5 solves (the T = 20 torque solves are the dear ones).
TEST(DdpRobustness, TorqueFormT5) {
  robustness<Torque, 5>([] { return reference_torque_problem(); }, 30000, 1);
}
TEST(DdpRobustness, TorqueFormT20) {
  robustness<Torque, 20>([] { return reference_torque_problem(); }, 10000, 3);
}
TEST(DdpRobustness, PaperFormT5) {
  robustness<Paper, 5>([] { return reference_paper_problem(); }, 40000, 2);
}
TEST(DdpRobustness, PaperFormT20) {
  robustness<Paper, 20>([] { return reference_paper_problem(); }, 20000, 4);
}

}  // namespace
