#pragma once
// Exit status of the DDP solver: every way a solve (or a slice of one) can end.
#include <cstdint>

namespace retro::ddp {

enum class SolverStatus : std::uint8_t {
  converged = 0,            // expected reduction or gradient norm below tolerance
  in_progress,              // a slice (iterate()) ended before the solve did; call iterate() again
  iteration_budget,         // Settings::max_iterations accepted steps taken without converging
  line_search_failed,       // no step size accepted and the regularisation cannot grow further
  regularisation_exhausted, // Q_uu (or the box QP) not positive definite even at the largest regularisation
  non_finite_input,         // x0, the initial controls or the problem parameters are NaN/inf
  rollout_diverged,         // the initial rollout produced a non-finite state or cost
  not_started,              // iterate() called before begin()
};

[[nodiscard]] constexpr const char* to_string(SolverStatus s) noexcept {
  switch (s) {
    case SolverStatus::converged: return "converged";
    case SolverStatus::in_progress: return "in_progress";
    case SolverStatus::iteration_budget: return "iteration_budget";
    case SolverStatus::line_search_failed: return "line_search_failed";
    case SolverStatus::regularisation_exhausted: return "regularisation_exhausted";
    case SolverStatus::non_finite_input: return "non_finite_input";
    case SolverStatus::rollout_diverged: return "rollout_diverged";
    case SolverStatus::not_started: return "not_started";
  }
  return "unknown";
}

// True for the statuses after which the solution is a usable (finite, limit-respecting) plan that came
// out of at least the initial rollout: everything except the input errors.
[[nodiscard]] constexpr bool has_plan(SolverStatus s) noexcept {
  return s != SolverStatus::non_finite_input && s != SolverStatus::rollout_diverged &&
         s != SolverStatus::not_started;
}

}  // namespace retro::ddp
