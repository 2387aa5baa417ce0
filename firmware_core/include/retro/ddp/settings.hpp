#pragma once
// What the user tunes in the DDP solver (immutable during a solve). Defaults follow the reference
// problem (docs/ddp.md): regularisation from 1e-9, line search 2^-k for k < 10, acceptance ratio 0.1.
#include <cstdint>

namespace retro::ddp {

enum class SolverMode : std::uint8_t {
  ilqr = 0,  // Gauss-Newton: dynamics linearised, second-order dynamics terms dropped
  full_ddp,  // adds V_x' f_xx, V_x' f_ux, V_x' f_uu when the problem provides dynamics_hessian()
};

template <typename S>
struct Settings {
  SolverMode mode = SolverMode::ilqr;
  int max_iterations = 100;                 // accepted steps per solve (the iteration budget)
  S stop_expected_reduction = S(1e-9);      // converged when |d1 + d2/2| < this
  S stop_gradient = S(0);                   // converged when the mean scaled step norm < this (0: off)
  int line_search_steps = 10;               // step sizes 1, 1/2, ..., 2^-(steps-1)
  S acceptance_ratio = S(0.1);              // accept when actual / expected reduction > this
  S regularisation_initial = S(1e-9);       // added to the diagonal of Q_uu
  S regularisation_min = S(1e-9);           // lower bound when decreasing (0 allowed)
  S regularisation_max = S(1e9);            // above this: regularisation_exhausted / line_search_failed
  S regularisation_factor = S(10);          // increase on failure, decrease on a full accepted step
  S regularisation_step = S(1e-9);          // smallest non-zero value (increase from 0 goes here)
  int box_qp_max_iterations = 100;          // projected-Newton iterations per stage
};

}  // namespace retro::ddp
