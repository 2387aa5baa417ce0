#pragma once
// What the caller reads back from the DDP solver (TinyMPC-style split: Settings / Workspace / Solution).
//
// After any exit with has_plan(status), every array below is finite and describes ONE nominal:
//   x_bar[0..T], u_bar[0..T-1]  the nominal trajectory (u_bar inside the control box, x_bar its rollout)
//   k[t], K[t]                  feed-forward and feedback gains of the last backward pass AT that nominal
//   V_x[t], V_xx[t]             the value-function expansion (t = 0..T) at the nominal
//   Q_uu[t]                     the (unregularised) control Hessian of Q at the nominal
//   f_x[t], f_u[t]              the dynamics linearisation at the nominal
//   clamped[t]                  bit i: control i is clamped by the box at stage t (its rows of K are zero)
// The time-varying feedback law is  u = u_bar[t] + k[t] + K[t] (x - x_bar[t])  (feedback_law()); the
// controller clamps it to the control box (clamp with the problem's control_bounds()).
#include <array>
#include <cstdint>

#include "retro/core/fixed_types.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/ddp/status.hpp"

namespace retro::ddp {

template <Problem P, int T>
struct Solution {
  static_assert(T > 0, "the horizon T must be positive");
  using S = typename P::Scalar;
  static constexpr int NX = P::NX;
  static constexpr int NU = P::NU;
  static constexpr int horizon = T;
  using State = Vec<S, NX>;
  using Control = Vec<S, NU>;

  SolverStatus status = SolverStatus::not_started;
  int iterations = 0;              // accepted steps of the current solve
  int backward_passes = 0;         // backward passes of the current solve (including retries)
  S cost = S(0);                   // total cost of the nominal
  S expected_reduction = S(0);     // |d1 + d2/2| of the last backward pass
  S gradient_norm = S(0);          // mean over t of max_i |k_ti| / (|u_bar_ti| + 1)
  S regularisation = S(0);         // regularisation of the last backward pass
  S last_step = S(0);              // step size of the last accepted line search

  std::array<State, T + 1> x_bar{};
  std::array<Control, T> u_bar{};
  std::array<Control, T> k{};
  std::array<Mat<S, NU, NX>, T> K{};
  std::array<State, T + 1> V_x{};
  std::array<Mat<S, NX, NX>, T + 1> V_xx{};
  std::array<Mat<S, NU, NU>, T> Q_uu{};
  std::array<Mat<S, NX, NX>, T> f_x{};
  std::array<Mat<S, NX, NU>, T> f_u{};
  std::array<std::uint32_t, T> clamped{};

  // The exported feedback law at stage t (0 <= t < T; t is clamped into range): u_bar + k + K (x - x_bar).
  // Not clamped to the control box. No failure mode (finite in, finite out).
  [[nodiscard]] Control feedback_law(int t, const State& x) const noexcept {
    const int s = t < 0 ? 0 : (t >= T ? T - 1 : t);
    const auto i = static_cast<std::size_t>(s);
    Control u = u_bar[i] + k[i];
    u.noalias() += K[i] * (x - x_bar[i]);
    return u;
  }
  // The same law without the feed-forward k (the law around the nominal itself: u_bar + K (x - x_bar)).
  [[nodiscard]] Control tracking_law(int t, const State& x) const noexcept {
    const int s = t < 0 ? 0 : (t >= T ? T - 1 : t);
    const auto i = static_cast<std::size_t>(s);
    Control u = u_bar[i];
    u.noalias() += K[i] * (x - x_bar[i]);
    return u;
  }
};

}  // namespace retro::ddp
