#pragma once
// The DDP solver's scratch memory: everything a solve writes besides the Solution. Preallocated,
// fixed size: sizeof(Workspace<P, T>) + sizeof(Solution<P, T>) is the solver's whole memory footprint.
#include <array>
#include <cstdint>

#include "retro/core/fixed_types.hpp"
#include "retro/ddp/box_qp.hpp"
#include "retro/ddp/problem.hpp"

namespace retro::ddp {

enum class SolverPhase : std::uint8_t {
  idle = 0,        // nothing begun (or the last solve ended)
  need_backward,   // derivatives at the nominal are current; next: backward pass
};

template <Problem P, int T>
struct Workspace {
  using S = typename P::Scalar;
  static constexpr int NX = P::NX;
  static constexpr int NU = P::NU;

  typename P::Data data{};               // the problem's own scratch (e.g. ArmData)
  Vec<S, NX> x0 = Vec<S, NX>::Zero();    // initial state of the current solve
  std::array<Vec<S, NU>, T> u_lower{};   // control box, cached at begin()
  std::array<Vec<S, NU>, T> u_upper{};
  bool bounded = false;                  // any finite bound (else the box QP is skipped)

  // Cost derivatives at the nominal (dynamics derivatives live in the Solution).
  std::array<Vec<S, NX>, T + 1> l_x{};
  std::array<Vec<S, NU>, T> l_u{};
  std::array<Mat<S, NX, NX>, T + 1> l_xx{};
  std::array<Mat<S, NU, NU>, T> l_uu{};
  std::array<Mat<S, NU, NX>, T> l_ux{};

  // Line-search candidate.
  std::array<Vec<S, NX>, T + 1> x_try{};
  std::array<Vec<S, NU>, T> u_try{};
  S cost_try = S(0);

  // One stage of the backward pass (solver.hpp, backward_pass, names the terms).
  Vec<S, NX> Q_x = Vec<S, NX>::Zero();
  Vec<S, NU> Q_u = Vec<S, NU>::Zero();
  Mat<S, NX, NU> Q_xu = Mat<S, NX, NU>::Zero();   // Q_ux', kept transposed
  Mat<S, NX, NX> fxT = Mat<S, NX, NX>::Zero();   // f_x'
  Mat<S, NU, NX> fuT = Mat<S, NU, NX>::Zero();   // f_u'
  Mat<S, NX, NX> AtV = Mat<S, NX, NX>::Zero();    // f_x' V_xx[t+1]
  Mat<S, NX, NU> VB = Mat<S, NX, NU>::Zero();     // V_xx[t+1] f_u
  Mat<S, NU, NU> L = Mat<S, NU, NU>::Zero();      // LDL' factor of Q_uu + mu I (or of the box QP's masked free Hessian)
  Vec<S, NU> neg_inv_d = Vec<S, NU>::Zero();      // -1 / D of that factor (kernels::ldlt_in_place's form)
  Mat<S, NU, NU> Q_uu_reg = Mat<S, NU, NU>::Zero();  // Q_uu + mu I for the box QP
  Vec<S, NU> k_free = Vec<S, NU>::Zero();         // the unconstrained step (k, unless the box QP runs)
  Vec<S, NU> Quu_k = Vec<S, NU>::Zero();
  Mat<S, NX, NU> Z = Mat<S, NX, NU>::Zero();      // Q_xu with the clamped columns zeroed
  Mat<S, NX, NU> Kt = Mat<S, NX, NU>::Zero();     // K'
  Mat<S, NX, NU> Mt = Mat<S, NX, NU>::Zero();     // K' Q_uu + 2 Q_xu
  Mat<S, NX, NX> H_xx = Mat<S, NX, NX>::Zero();  // full-DDP second-order terms (H_xx then takes l_xx too)
  Mat<S, NU, NX> H_ux = Mat<S, NU, NX>::Zero();
  Mat<S, NU, NU> H_uu = Mat<S, NU, NU>::Zero();
  BoxQpResult<S, NU> qp{};

  S d1 = S(0);  // sum_t k' Q_u        (expected change for step a: a d1 + a^2 d2 / 2)
  S d2 = S(0);  // sum_t k' Q_uu k
  S regularisation = S(0);
  SolverPhase phase = SolverPhase::idle;
  int attempts = 0;  // backward passes in this solve (bounds the total work)
};

}  // namespace retro::ddp
