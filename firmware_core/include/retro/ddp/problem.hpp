#pragma once
// The optimal-control problem concept the DDP solver is templated on.
//
// A problem type P provides (all per node, t = 0..T-1 running, the terminal node separately):
//   using Scalar = double (or float);      a floating-point type
//   static constexpr int NX, NU;            state and control dimensions (fixed, > 0)
//   struct Data;                            mutable scratch (e.g. the arm model's ArmData), default-constructible
//   S running(Data&, const X& x, const U& u, int t, X& x_next) const;            cost l(x,u,t), x' = f(x,u)
//   S running_derivatives(Data&, const X& x, const U& u, int t, RunningDerivatives<S,NX,NU>& d) const;
//        fills f_x, f_u, l_x, l_u, l_xx, l_uu, l_ux (the cost Hessians may be Gauss-Newton) and returns l
//   S terminal(Data&, const X& x) const;  S terminal_derivatives(Data&, const X& x, X& l_x, Mat<NX,NX>& l_xx) const;
//   void control_bounds(int t, U& lower, U& upper) const;     the control box (+-infinity for none)
// Optional:
//   bool valid() const;  false when the parameters (target, dt, ...) are unusable -> non_finite_input
//   void dynamics_hessian(Data&, const X& x, const U& u, int t, const X& lambda,
//                         Mat<NX,NX>& H_xx, Mat<NU,NX>& H_ux, Mat<NU,NU>& H_uu) const;
//        the second-order dynamics terms contracted with lambda (sum_i lambda_i d2 f_i), ADDED to the
//        outputs; used by SolverMode::full_ddp (without it full DDP equals iLQR).
#include <concepts>
#include <type_traits>

#include "retro/core/fixed_types.hpp"

namespace retro::ddp {

// Output references of one running node's derivatives (the solver points them into its storage).
template <typename S, int NX, int NU>
struct RunningDerivatives {
  Mat<S, NX, NX>& f_x;
  Mat<S, NX, NU>& f_u;
  Vec<S, NX>& l_x;
  Vec<S, NU>& l_u;
  Mat<S, NX, NX>& l_xx;
  Mat<S, NU, NU>& l_uu;
  Mat<S, NU, NX>& l_ux;
};

template <typename P>
concept HasProblemDimensions = requires {
  typename P::Scalar;
  typename P::Data;
  { P::NX } -> std::convertible_to<int>;
  { P::NU } -> std::convertible_to<int>;
} && std::floating_point<typename P::Scalar> && is_fixed_dimension<P::NX> && is_fixed_dimension<P::NU> &&
                               std::is_default_constructible_v<typename P::Data>;

template <typename P>
using StateOf = Vec<typename P::Scalar, P::NX>;
template <typename P>
using ControlOf = Vec<typename P::Scalar, P::NU>;

template <typename P>
concept HasDynamicsAndRunningCost =
    requires(const P& p, typename P::Data& d, const StateOf<P>& x, const ControlOf<P>& u, int t, StateOf<P>& xn,
             RunningDerivatives<typename P::Scalar, P::NX, P::NU>& rd) {
      { p.running(d, x, u, t, xn) } -> std::same_as<typename P::Scalar>;
      { p.running_derivatives(d, x, u, t, rd) } -> std::same_as<typename P::Scalar>;
    };

template <typename P>
concept HasTerminalCost = requires(const P& p, typename P::Data& d, const StateOf<P>& x, StateOf<P>& lx,
                                   Mat<typename P::Scalar, P::NX, P::NX>& lxx) {
  { p.terminal(d, x) } -> std::same_as<typename P::Scalar>;
  { p.terminal_derivatives(d, x, lx, lxx) } -> std::same_as<typename P::Scalar>;
};

template <typename P>
concept HasControlBounds = requires(const P& p, int t, ControlOf<P>& lo, ControlOf<P>& hi) {
  { p.control_bounds(t, lo, hi) } -> std::same_as<void>;
};

// The requirement of the solver. Split into named parts so that a wrong type's error says which part fails.
template <typename P>
concept Problem = HasProblemDimensions<P> && HasDynamicsAndRunningCost<P> && HasTerminalCost<P> &&
                  HasControlBounds<P>;

template <typename P>
concept HasDynamicsHessian =
    Problem<P> && requires(const P& p, typename P::Data& d, const StateOf<P>& x, const ControlOf<P>& u, int t,
                           const StateOf<P>& lambda, Mat<typename P::Scalar, P::NX, P::NX>& hxx,
                           Mat<typename P::Scalar, P::NU, P::NX>& hux, Mat<typename P::Scalar, P::NU, P::NU>& huu) {
      { p.dynamics_hessian(d, x, u, t, lambda, hxx, hux, huu) } -> std::same_as<void>;
    };

template <typename P>
concept HasValidity = requires(const P& p) {
  { p.valid() } -> std::convertible_to<bool>;
};

}  // namespace retro::ddp
