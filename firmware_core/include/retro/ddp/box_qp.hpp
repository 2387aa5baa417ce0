#pragma once
// Projected-Newton box QP (Tassa, Mansard, Todorov, "Control-limited differential dynamic programming",
// ICRA 2014, Algorithm 2):  minimise 0.5 x'Hx + g'x  subject to  lower <= x <= upper.
//
// Fixed size: the free-subspace Hessian H_ff is factorised as the full N x N matrix whose clamped rows
// and columns are replaced by the identity ("masked" Hessian), so one fixed-size Cholesky serves every
// active set and solves with it leave the clamped entries at zero.
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "retro/core/fixed_types.hpp"

namespace retro::ddp {

enum class BoxQpStatus : std::uint8_t {
  ok = 0,              // converged (small free gradient, small improvement, or all dimensions clamped)
  not_positive_definite,  // H_ff not positive definite: the caller increases the regularisation
  no_descent,          // line search could not improve (x is still feasible and the best found)
  iteration_budget,    // max_iterations reached (x feasible, best found)
};

template <typename S, int N>
struct BoxQpResult {
  Vec<S, N> x;                          // the minimiser (always inside the box when the bounds are ordered)
  std::uint32_t clamped = 0;            // bit i set: dimension i is clamped at a bound (with the gradient pushing out)
  Eigen::LLT<Mat<S, N, N>> factor;      // Cholesky of the masked free Hessian of the last active set
  Mat<S, N, N> masked;                  // the masked free Hessian itself
  BoxQpStatus status = BoxQpStatus::ok;
  int iterations = 0;
};

namespace detail {
template <typename S, int N>
inline Vec<S, N> clamp_box(const Vec<S, N>& x, const Vec<S, N>& lo, const Vec<S, N>& hi) noexcept {
  return x.cwiseMax(lo).cwiseMin(hi);
}
template <typename S, int N>
inline bool masked_factorise(const Mat<S, N, N>& H, std::uint32_t clamped, BoxQpResult<S, N>& r) noexcept {
  r.masked = H;
  for (int i = 0; i < N; ++i) {
    if ((clamped >> i) & 1u) {
      r.masked.row(i).setZero();
      r.masked.col(i).setZero();
      r.masked(i, i) = S(1);
    }
  }
  r.factor.compute(r.masked);
  if (r.factor.info() != Eigen::Success) return false;
  // A NaN Hessian can pass the factorisation; check the factor's diagonal.
  for (int i = 0; i < N; ++i) {
    const S d = r.factor.matrixLLT()(i, i);
    if (!(d > S(0)) || !std::isfinite(d)) return false;
  }
  return true;
}
}  // namespace detail

// Solves the box QP from the starting point x0 (projected into the box first).
// Preconditions: lower <= upper elementwise (infinite bounds allowed), H symmetric.
// Failure modes: not_positive_definite (r.x is the projected x0, finite if inputs are), no_descent and
// iteration_budget (r.x is the best feasible point found). Bounded: max_iterations outer iterations,
// each with at most 100 projected line-search steps.
template <typename S, int N>
inline void box_qp(const Mat<S, N, N>& H, const Vec<S, N>& g, const Vec<S, N>& lower, const Vec<S, N>& upper,
                   const Vec<S, N>& x0, int max_iterations, BoxQpResult<S, N>& r) noexcept {
  static_assert(N > 0 && N <= 32, "box_qp: the clamped set is a 32-bit mask");
  constexpr S kMinGrad = S(1e-13);
  constexpr S kMinRelImprove = S(1e-13);
  constexpr S kStepDec = S(0.6);
  constexpr S kArmijo = S(0.1);
  constexpr int kMaxLineSteps = 100;  // 0.6^100 ~ 6e-23
  r.x = detail::clamp_box<S, N>(x0, lower, upper);
  r.status = BoxQpStatus::ok;
  r.iterations = 0;
  S value = r.x.dot(g) + S(0.5) * r.x.dot(H * r.x);
  S old_value = value;
  std::uint32_t clamped = 0;
  bool factorised = false;
  for (int iter = 0; iter < max_iterations; ++iter) {
    r.iterations = iter + 1;
    if (iter > 0 && (old_value - value) < kMinRelImprove * std::abs(old_value)) break;
    old_value = value;
    const Vec<S, N> grad = g + H * r.x;
    std::uint32_t new_clamped = 0;
    for (int i = 0; i < N; ++i) {
      const bool at_lo = r.x(i) == lower(i) && grad(i) > S(0);
      const bool at_hi = r.x(i) == upper(i) && grad(i) < S(0);
      if (at_lo || at_hi) new_clamped |= (1u << i);
    }
    constexpr std::uint32_t kAll = (N == 32) ? 0xffffffffu : ((1u << N) - 1u);
    if (new_clamped == kAll) {  // every dimension pushed against a bound: nothing left to optimise
      clamped = new_clamped;
      if (!detail::masked_factorise<S, N>(H, clamped, r)) r.status = BoxQpStatus::not_positive_definite;
      factorised = true;
      break;
    }
    if (!factorised || new_clamped != clamped) {
      clamped = new_clamped;
      if (!detail::masked_factorise<S, N>(H, clamped, r)) {
        r.status = BoxQpStatus::not_positive_definite;
        r.clamped = clamped;
        return;
      }
      factorised = true;
    }
    S free_grad_sq = S(0);
    for (int i = 0; i < N; ++i)
      if (!((clamped >> i) & 1u)) free_grad_sq += grad(i) * grad(i);
    if (free_grad_sq < kMinGrad * kMinGrad) break;
    // Newton step on the free dimensions with the clamped ones held: search_f = -H_ff^-1 (g + H x_c)_f - x_f.
    Vec<S, N> xc = r.x;
    for (int i = 0; i < N; ++i)
      if (!((clamped >> i) & 1u)) xc(i) = S(0);
    Vec<S, N> grad_c = g + H * xc;
    for (int i = 0; i < N; ++i)
      if ((clamped >> i) & 1u) grad_c(i) = S(0);
    Vec<S, N> search = -r.factor.solve(grad_c);
    for (int i = 0; i < N; ++i) search(i) = ((clamped >> i) & 1u) ? S(0) : search(i) - r.x(i);
    const S sdotg = search.dot(grad);
    if (!(sdotg < S(0))) break;  // no descent direction left (converged to rounding)
    S step = S(1);
    bool accepted = false;
    Vec<S, N> candidate;
    S cand_value = value;
    for (int ls = 0; ls < kMaxLineSteps; ++ls) {
      candidate = detail::clamp_box<S, N>(r.x + step * search, lower, upper);
      cand_value = candidate.dot(g) + S(0.5) * candidate.dot(H * candidate);
      if ((cand_value - value) / (step * sdotg) >= kArmijo) {
        accepted = true;
        break;
      }
      step *= kStepDec;
    }
    if (!accepted) {
      r.status = BoxQpStatus::no_descent;
      break;
    }
    r.x = candidate;
    value = cand_value;
    if (iter + 1 == max_iterations) r.status = BoxQpStatus::iteration_budget;
  }
  if (!factorised && !detail::masked_factorise<S, N>(H, clamped, r)) r.status = BoxQpStatus::not_positive_definite;
  r.clamped = clamped;
}

}  // namespace retro::ddp
