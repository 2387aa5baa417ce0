#pragma once
// A time-varying linear-quadratic problem (the solver's exactness test and the Riccati benchmark):
//   x' = A_t x + B_t u + c_t
//   l(x,u,t) = 0.5 x'Q_t x + 0.5 u'R_t u + u'S_t x + q_t'x + r_t'u,   l_T(x) = 0.5 x'Q_T x + q_T'x
//   optional box  u_lower_t <= u <= u_upper_t  (default +-infinity).
// Large (T copies of every matrix): allocate statically or once.
#include <array>
#include <limits>

#include "retro/core/fixed_types.hpp"
#include "retro/ddp/problem.hpp"

namespace retro::ddp {

template <typename S, int NX_, int NU_, int T>
struct LqProblem {
  static_assert(is_fixed_dimension<NX_> && is_fixed_dimension<NU_> && T > 0, "LqProblem: bad dimensions");
  using Scalar = S;
  static constexpr int NX = NX_;
  static constexpr int NU = NU_;
  struct Data {};

  std::array<Mat<S, NX, NX>, T> A{};
  std::array<Mat<S, NX, NU>, T> B{};
  std::array<Vec<S, NX>, T> c{};
  std::array<Mat<S, NX, NX>, T + 1> Q{};
  std::array<Mat<S, NU, NU>, T> R{};
  std::array<Mat<S, NU, NX>, T> S_ux{};
  std::array<Vec<S, NX>, T + 1> q{};
  std::array<Vec<S, NU>, T> r{};
  std::array<Vec<S, NU>, T> u_lower{};
  std::array<Vec<S, NU>, T> u_upper{};

  // Every term starts at zero (Eigen leaves fixed-size matrices uninitialised, so `{}` alone does not)
  // and the box at +-infinity (none).
  LqProblem() noexcept {
    for (auto& m : A) m.setZero();
    for (auto& m : B) m.setZero();
    for (auto& v : c) v.setZero();
    for (auto& m : Q) m.setZero();
    for (auto& m : R) m.setZero();
    for (auto& m : S_ux) m.setZero();
    for (auto& v : q) v.setZero();
    for (auto& v : r) v.setZero();
    for (auto& l : u_lower) l.setConstant(-std::numeric_limits<S>::infinity());
    for (auto& u : u_upper) u.setConstant(std::numeric_limits<S>::infinity());
  }

  static std::size_t ix(int t) noexcept { return static_cast<std::size_t>(t); }

  S running(Data&, const Vec<S, NX>& x, const Vec<S, NU>& u, int t, Vec<S, NX>& xn) const noexcept {
    const auto i = ix(t);
    xn = c[i];
    xn.noalias() += A[i] * x;
    xn.noalias() += B[i] * u;
    return S(0.5) * x.dot(Q[i] * x) + S(0.5) * u.dot(R[i] * u) + u.dot(S_ux[i] * x) + q[i].dot(x) + r[i].dot(u);
  }
  S running_derivatives(Data& d, const Vec<S, NX>& x, const Vec<S, NU>& u, int t,
                        RunningDerivatives<S, NX, NU>& out) const noexcept {
    const auto i = ix(t);
    out.f_x = A[i];
    out.f_u = B[i];
    out.l_x = Q[i] * x + S_ux[i].transpose() * u + q[i];
    out.l_u = R[i] * u + S_ux[i] * x + r[i];
    out.l_xx = Q[i];
    out.l_uu = R[i];
    out.l_ux = S_ux[i];
    Vec<S, NX> xn;
    return running(d, x, u, t, xn);
  }
  S terminal(Data&, const Vec<S, NX>& x) const noexcept { return S(0.5) * x.dot(Q[ix(T)] * x) + q[ix(T)].dot(x); }
  S terminal_derivatives(Data& d, const Vec<S, NX>& x, Vec<S, NX>& lx, Mat<S, NX, NX>& lxx) const noexcept {
    lx = Q[ix(T)] * x + q[ix(T)];
    lxx = Q[ix(T)];
    return terminal(d, x);
  }
  void control_bounds(int t, Vec<S, NU>& lo, Vec<S, NU>& hi) const noexcept {
    lo = u_lower[ix(t)];
    hi = u_upper[ix(t)];
  }
};

}  // namespace retro::ddp
