#pragma once
// Single-shooting transcription of a DDP problem for Ipopt (test and benchmark reference, host only):
// minimise J(u_0..u_{T-1}) = sum_t l(x_t, u_t, t) + l_T(x_T), x_{t+1} = f(x_t, u_t), subject to the
// control box. Ipopt gets J and its exact gradient (adjoint recursion over the problem's first
// derivatives, themselves checked against finite differences in test_ddp_panda.cpp) and a Gauss-Newton
// Hessian model built from the linearised dynamics; nothing of the DDP machinery (backward pass, box QP,
// line search) is shared.
#include <Eigen/Dense>
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "retro/ddp/problem.hpp"

namespace retro::ddp::testing {

using Ipopt::Index;
using Ipopt::Number;

template <typename P, int T>
class ShootingNlp : public Ipopt::TNLP {
 public:
  static constexpr int NX = P::NX, NU = P::NU;
  ShootingNlp(const P& p, const StateOf<P>& x0, const std::vector<double>& u_init) : p_(p), x0_(x0), u0_(u_init) {}
  std::vector<double> u_opt;
  double cost_opt = 0;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = T * NU;
    m = 0;
    nnz_jac = 0;
    nnz_h = (T * NU) * (T * NU + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* lo, Number* hi, Index, Number*, Number*) override {
    for (int t = 0; t < T; ++t) {
      ControlOf<P> l, h;
      p_.control_bounds(t, l, h);
      for (int i = 0; i < NU; ++i) {
        lo[t * NU + i] = std::isfinite(l(i)) ? l(i) : -1e20;
        hi[t * NU + i] = std::isfinite(h(i)) ? h(i) : 1e20;
      }
    }
    return n == T * NU;
  }
  bool get_starting_point(Index n, bool, Number* z, bool, Number*, Number*, Index, bool, Number*) override {
    for (Index i = 0; i < n; ++i) z[i] = u0_[static_cast<std::size_t>(i)];
    return true;
  }
  bool eval_f(Index, const Number* z, bool, Number& f) override {
    StateOf<P> x = x0_, xn;
    f = 0;
    for (int t = 0; t < T; ++t) {
      f += p_.running(d_, x, control(z, t), t, xn);
      x = xn;
    }
    f += p_.terminal(d_, x);
    return std::isfinite(f);
  }
  bool eval_grad_f(Index, const Number* z, bool, Number* g) override {
    std::vector<StateOf<P>> xs(T + 1);
    std::vector<Mat<double, NX, NX>> fx(T);
    std::vector<Mat<double, NX, NU>> fu(T);
    std::vector<Vec<double, NX>> lx(T);
    std::vector<Vec<double, NU>> lu(T);
    Mat<double, NX, NX> lxx;
    Mat<double, NU, NU> luu;
    Mat<double, NU, NX> lux;
    xs[0] = x0_;
    for (int t = 0; t < T; ++t) {
      const auto i = static_cast<std::size_t>(t);
      p_.running(d_, xs[i], control(z, t), t, xs[i + 1]);
      RunningDerivatives<double, NX, NU> rd{fx[i], fu[i], lx[i], lu[i], lxx, luu, lux};
      p_.running_derivatives(d_, xs[i], control(z, t), t, rd);
    }
    Vec<double, NX> lam;
    Mat<double, NX, NX> txx;
    p_.terminal_derivatives(d_, xs[T], lam, txx);
    for (int t = T - 1; t >= 0; --t) {
      const auto i = static_cast<std::size_t>(t);
      const Vec<double, NU> gu = lu[i] + fu[i].transpose() * lam;
      for (int k = 0; k < NU; ++k) g[t * NU + k] = gu(k);
      lam = (lx[i] + fx[i].transpose() * lam).eval();
    }
    return true;
  }
  // Hessian: the Gauss-Newton Hessian of J(U) (dynamics linearised, the cost's own Hessians), dense lower
  // triangle. Ipopt only needs a reasonable Hessian model; its optimality test uses the exact gradient.
  bool eval_h(Index n, const Number* z, bool, Number obj_factor, Index, const Number*, bool, Index nele,
              Index* irow, Index* jcol, Number* values) override {
    if (values == nullptr) {
      Index k = 0;
      for (Index i = 0; i < n; ++i)
        for (Index j = 0; j <= i; ++j) {
          irow[k] = i;
          jcol[k] = j;
          ++k;
        }
      return k == nele;
    }
    using Eigen::MatrixXd;
    MatrixXd H = MatrixXd::Zero(n, n);
    MatrixXd Sx = MatrixXd::Zero(NX, n);  // d x_t / d U
    StateOf<P> x = x0_, xn;
    Mat<double, NX, NX> fx, lxx;
    Mat<double, NX, NU> fu;
    Vec<double, NX> lx;
    Vec<double, NU> lu;
    Mat<double, NU, NU> luu;
    Mat<double, NU, NX> lux;
    for (int t = 0; t < T; ++t) {
      const ControlOf<P> u = control(z, t);
      RunningDerivatives<double, NX, NU> rd{fx, fu, lx, lu, lxx, luu, lux};
      p_.running_derivatives(d_, x, u, t, rd);
      p_.running(d_, x, u, t, xn);
      const MatrixXd lxxS = MatrixXd(lxx) * Sx;
      H += Sx.transpose() * lxxS;
      const MatrixXd luxS = MatrixXd(lux) * Sx;  // NU x n
      H.middleRows(t * NU, NU) += luxS;
      H.middleCols(t * NU, NU) += luxS.transpose();
      H.block(t * NU, t * NU, NU, NU) += MatrixXd(luu);
      MatrixXd Sn = MatrixXd(fx) * Sx;
      Sn.middleCols(t * NU, NU) += MatrixXd(fu);
      Sx = Sn;
      x = xn;
    }
    Vec<double, NX> tx;
    Mat<double, NX, NX> txx;
    p_.terminal_derivatives(d_, x, tx, txx);
    H += Sx.transpose() * MatrixXd(txx) * Sx;
    Index k = 0;
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j <= i; ++j) values[k++] = obj_factor * 0.5 * (H(i, j) + H(j, i));
    return true;
  }
  bool eval_g(Index, const Number*, bool, Index, Number*) override { return true; }
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index*, Index*, Number*) override { return true; }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* z, const Number*, const Number*, Index,
                         const Number*, const Number*, Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    u_opt.assign(z, z + n);
    cost_opt = obj;
  }

 private:
  static ControlOf<P> control(const Number* z, int t) {
    ControlOf<P> u;
    for (int k = 0; k < NU; ++k) u(k) = z[t * NU + k];
    return u;
  }
  const P& p_;
  StateOf<P> x0_;
  std::vector<double> u0_;
  typename P::Data d_{};
};

struct IpoptResult {
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  bool initialised = false;
  double cost = 0;
  int iterations = 0;
  std::vector<double> u;  // T x NU, row-major by stage
  [[nodiscard]] bool solved() const {
    return status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  }
};

// Ipopt on the shooting NLP from `u_init` (T x NU), no scaling, tolerance `tol` (Ipopt's acceptable level
// 10 tol for 5 iterations). RETRO_IPOPT_PRINT=1 in the environment prints Ipopt's log.
template <typename P, int T>
IpoptResult solve_with_ipopt(const P& p, const StateOf<P>& x0, const std::vector<double>& u_init,
                             double tol = 1e-10) {
  IpoptResult r;
  Ipopt::SmartPtr<ShootingNlp<P, T>> nlp = new ShootingNlp<P, T>(p, x0, u_init);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", std::getenv("RETRO_IPOPT_PRINT") ? 5 : 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", tol);
  app->Options()->SetNumericValue("acceptable_tol", 10 * tol);
  app->Options()->SetIntegerValue("acceptable_iter", 5);
  app->Options()->SetIntegerValue("max_iter", 1000);
  app->Options()->SetStringValue("nlp_scaling_method", "none");
  r.initialised = app->Initialize() == Ipopt::Solve_Succeeded;
  if (!r.initialised) return r;
  r.status = app->OptimizeTNLP(nlp);
  r.cost = nlp->cost_opt;
  r.u = nlp->u_opt;
  if (Ipopt::IsValid(app->Statistics())) r.iterations = app->Statistics()->IterationCount();
  return r;
}

// The same control sequence repeated T times, in the NLP's layout.
template <typename P, int T>
std::vector<double> repeated_controls(const ControlOf<P>& u) {
  std::vector<double> z(static_cast<std::size_t>(T * P::NU));
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < P::NU; ++k) z[static_cast<std::size_t>(t * P::NU + k)] = u(k);
  return z;
}

// A Solution's nominal controls in the NLP's layout.
template <typename P, int T, typename Controls>
std::vector<double> flatten_controls(const Controls& us) {
  std::vector<double> z(static_cast<std::size_t>(T * P::NU));
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < P::NU; ++k) z[static_cast<std::size_t>(t * P::NU + k)] = us[static_cast<std::size_t>(t)](k);
  return z;
}

}  // namespace retro::ddp::testing
