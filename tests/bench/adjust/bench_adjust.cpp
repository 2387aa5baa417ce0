// RETRO adjustment benchmark (docs/retro_math.md, "Measured"):
//   1. the paper-form Panda problem (NX 13, NU 7), T = 100: one paper-form adjustment and one
//      sensitivity-form adjustment after a target move, against one warm-started DDP iteration and a full
//      DDP re-solve (the multiple-run baseline) measured in the same run; ratios printed (targets: > 10x
//      and > 100x), plus the cost of each plan under the moved target;
//   2. a sweep over T of both adjustments (synthetic nominal with the same dimensions), with the
//      log-log slope of time against T (linear: slope 1).
// Timing: median of repeated runs (steady_clock). Run: build-<dir>/tests/bench/adjust/bench_adjust
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "retro/adjust/adjust.hpp"
#include "retro/adjust/ddp_adapter.hpp"
#include "retro/adjust/panda_coupling.hpp"
#include "retro/ddp/panda_paper_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/model/panda.hpp"

namespace {

using namespace retro;
using Clock = std::chrono::steady_clock;
using Paper = ddp::PandaPaperProblem<double>;

template <typename F>
double median_us(int reps, F&& f) {
  std::vector<double> t;
  t.reserve(static_cast<std::size_t>(reps));
  for (int r = 0; r < reps; ++r) {
    const auto a = Clock::now();
    f();
    const auto b = Clock::now();
    t.push_back(std::chrono::duration<double, std::micro>(b - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

template <int T>
double plan_cost(const Paper& p, Paper::Data& d, const Paper::State& x0,
                 const std::array<Paper::Control, static_cast<std::size_t>(T)>& u) {
  Paper::State x = x0, xn;
  double c = 0;
  for (int t = 0; t < T; ++t) {
    Paper::Control lo, hi;
    p.control_bounds(t, lo, hi);
    const Paper::Control ut = u[static_cast<std::size_t>(t)].cwiseMax(lo).cwiseMin(hi);
    c += p.running(d, x, ut, t, xn);
    x = xn;
  }
  return c + p.terminal(d, x);
}

template <int T>
using Beliefs = std::array<belief::Gaussian3<double>, static_cast<std::size_t>(T + 1)>;

template <int T>
void fill_beliefs(const Vec3<double>& mean, double sigma, Beliefs<T>& b) {
  for (auto& g : b) {
    g.mean = mean;
    g.covariance = sigma * sigma * Mat3<double>::Identity();
  }
}

void panda_t100() {
  constexpr int T = 100;
  auto p = std::make_unique<Paper>();
  p->model = model::make_panda<double>();
  p->dt = 0.01;
  p->cost.target = Vec3<double>(0.55, 0.15, 0.45);
  p->cost.q_ref = model::panda_home<double>();
  Paper::Data d;
  const Paper::State x0 = p->initial_state(d, model::panda_home<double>());
  auto base = std::make_unique<ddp::Solver<Paper, T>>();
  ddp::cold_start(base->solution, Paper::Control::Zero().eval());
  const auto st = base->solve(*p, x0);
  std::printf("paper-form Panda, T = %d, dt = %.3f s: base DDP %s in %d iterations, cost %.6f\n", T, p->dt,
              ddp::to_string(st), base->solution.iterations, base->solution.cost);

  auto n = std::make_unique<adjust::Nominal<double, 13, 7, T>>();
  adjust::DdpAdapterScratch<Paper> scratch;
  auto cache = std::make_unique<adjust::SensitivityCache<double, 13, 7, T>>();
  double adapter_us = median_us(21, [&] {
    (void)adjust::nominal_from_ddp(*p, d, scratch, base->solution, 0.0, p->dt, *n);
    (void)adjust::set_target_coupling(*p, *n);
  });
  const double prepare_us = median_us(51, [&] { (void)adjust::prepare_sensitivity(*n, *cache); });
  std::printf("  adapter status %s, prepare status %s\n",
              adjust::to_string(adjust::nominal_from_ddp(*p, d, scratch, base->solution, 0.0, p->dt, *n)),
              adjust::to_string(adjust::set_target_coupling(*p, *n)));
  (void)adjust::prepare_sensitivity(*n, *cache);

  const Vec3<double> move(0.03, -0.02, 0.02);  // m: the intercept moved by 4.1 cm
  Beliefs<T> prior, post;
  fill_beliefs<T>(p->cost.target, 0.05, prior);
  fill_beliefs<T>(p->cost.target + move, 0.03, post);
  auto pws = std::make_unique<adjust::PaperWorkspace<double, 13, 7, T>>();
  auto sws = std::make_unique<adjust::SensitivityWorkspace<double, 13, 7, T>>();
  auto pa = std::make_unique<adjust::Adjustment<double, 13, 7, T>>();
  auto sa = std::make_unique<adjust::Adjustment<double, 13, 7, T>>();
  adjust::PaperSettings<double> ps;
  std::array<double, T + 1> kl{};
  const double kl_us = median_us(201, [&] { (void)adjust::detect_shift<double, T>(prior, post, 0.1, kl); });
  const double paper_us = median_us(201, [&] { (void)adjust::paper_adjust(*n, prior, post, ps, *pws, *pa); });
  const double sens_us = median_us(201, [&] { (void)adjust::sensitivity_adjust(*n, *cache, prior, post, *sws, *sa); });

  // Baselines on the moved target (the paper form carries the target in the state).
  Paper moved = *p;
  moved.cost.target = p->cost.target + move;
  const Paper::State x0m = moved.initial_state(d, model::panda_home<double>());
  auto warm = std::make_unique<ddp::Solver<Paper, T>>();
  const double warm_iter_us = median_us(21, [&] {
    warm->solution.u_bar = base->solution.u_bar;
    (void)ddp::begin(moved, warm->settings, warm->workspace, warm->solution, x0m);
    (void)ddp::iterate(moved, warm->settings, warm->workspace, warm->solution, 1);
  });
  auto full = std::make_unique<ddp::Solver<Paper, T>>();
  ddp::SolverStatus full_st = ddp::SolverStatus::not_started;
  const double full_us = median_us(5, [&] {
    ddp::cold_start(full->solution, Paper::Control::Zero().eval());
    full_st = full->solve(moved, x0m);
  });
  std::printf("  one warm DDP iteration: %.1f us; full re-solve: %.1f us (%s, %d iterations)\n", warm_iter_us, full_us,
              ddp::to_string(full_st), full->solution.iterations);
  std::printf("  detect_shift %.2f us | paper-form adjustment %.2f us (%s) | sensitivity-form %.2f us (%s)\n", kl_us,
              paper_us, adjust::to_string(pa->status), sens_us, adjust::to_string(sa->status));
  std::printf("  once per plan: adapter + coupling %.1f us, prepare_sensitivity %.1f us\n", adapter_us, prepare_us);
  std::printf("  ratio full re-solve / paper adjustment      = %8.1f  (target >= 100)\n", full_us / paper_us);
  std::printf("  ratio full re-solve / sensitivity adjustment = %8.1f  (target >= 100)\n", full_us / sens_us);
  std::printf("  ratio warm iteration / paper adjustment      = %8.1f  (target >= 10)\n", warm_iter_us / paper_us);
  std::printf("  ratio warm iteration / sensitivity adjustment = %7.1f  (target >= 10)\n", warm_iter_us / sens_us);

  // Quality under the moved target.
  std::array<Paper::Control, T> u_paper = base->solution.u_bar, u_sens = base->solution.u_bar;
  for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t) {
    u_paper[t] += pa->delta_u[t];
    u_sens[t] += sa->delta_u[t];
  }
  const double c_nom = plan_cost<T>(moved, d, x0m, base->solution.u_bar);
  const double c_pap = plan_cost<T>(moved, d, x0m, u_paper);
  const double c_sen = plan_cost<T>(moved, d, x0m, u_sens);
  const double c_opt = full->solution.cost;
  double dot_p = 0, dot_s = 0, np = 0, ns = 0, nr = 0;
  for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t) {
    const Paper::Control r = full->solution.u_bar[t] - base->solution.u_bar[t];
    dot_p += r.dot(pa->delta_u[t]);
    dot_s += r.dot(sa->delta_u[t]);
    np += pa->delta_u[t].squaredNorm();
    ns += sa->delta_u[t].squaredNorm();
    nr += r.squaredNorm();
  }
  std::printf("  cost under the moved target: nominal %.6f, paper-form %.6f, sensitivity-form %.6f, re-solved %.6f\n",
              c_nom, c_pap, c_sen, c_opt);
  std::printf("  cosine to the re-solved change: paper-form %.4f, sensitivity-form %.4f\n", dot_p / std::sqrt(np * nr),
              dot_s / std::sqrt(ns * nr));
  // The paper form with the one-step Newton metric Q_uu instead of R, and with a step scale.
  for (double scale : {1.0, 0.01, 1e-3, 1e-4}) {
    for (adjust::ControlMetric m : {adjust::ControlMetric::cost_hessian, adjust::ControlMetric::q_uu}) {
      ps.metric = m;
      ps.step_scale = scale;
      (void)adjust::paper_adjust(*n, prior, post, ps, *pws, *pa);
      std::array<Paper::Control, T> u = base->solution.u_bar;
      double dp = 0, nn = 0;
      for (std::size_t t = 0; t < static_cast<std::size_t>(T); ++t) {
        u[t] += pa->delta_u[t];
        dp += (full->solution.u_bar[t] - base->solution.u_bar[t]).dot(pa->delta_u[t]);
        nn += pa->delta_u[t].squaredNorm();
      }
      std::printf("  paper-form metric %-12s step_scale %.2f: cost %.6f, cosine %.4f\n",
                  m == adjust::ControlMetric::q_uu ? "Q_uu" : "R (l_uu)", scale, plan_cost<T>(moved, d, x0m, u),
                  dp / std::sqrt(nn * nr));
    }
  }
}

// ---- sweep over T ------------------------------------------------------------------------------------
template <int T>
void sweep_point(std::vector<double>& ts, std::vector<double>& paper, std::vector<double>& sens) {
  auto n = std::make_unique<adjust::Nominal<double, 13, 7, T>>();
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    n->x_bar[i].setConstant(0.1);
    n->task_point[i] = Vec3<double>(0.5, 0.1, 0.4);
    n->task_jacobian[i].setZero();
    n->task_jacobian[i].template block<3, 3>(0, 7).setIdentity();
    n->task_jacobian[i].template block<3, 3>(0, 10) = -Mat3<double>::Identity();
    n->target_weight[i] = (t == T ? 100.0 : 0.01) * Mat3<double>::Identity();
    if (t == T) break;
    n->u_bar[i].setZero();
    n->f_x[i] = Mat<double, 13, 13>::Identity();
    n->f_x[i].template block<3, 7>(7, 0).setConstant(0.3);
    n->f_u[i].setZero();
    n->f_u[i].template block<7, 7>(0, 0) = 0.01 * Mat<double, 7, 7>::Identity();
    n->f_u[i].template block<3, 7>(7, 0).setConstant(0.003);
    n->K[i].setConstant(-0.1);
    n->Q_uu[i] = 1e-3 * Mat<double, 7, 7>::Identity();
    n->l_uu[i] = 1e-4 * Mat<double, 7, 7>::Identity();
    n->u_free[i].setOnes();
  }
  n->dt_s = 0.01;
  ++n->linearisation_revision;
  auto cache = std::make_unique<adjust::SensitivityCache<double, 13, 7, T>>();
  (void)adjust::prepare_sensitivity(*n, *cache);
  auto prior = std::make_unique<Beliefs<T>>(), post = std::make_unique<Beliefs<T>>();
  fill_beliefs<T>(Vec3<double>(0.5, 0.1, 0.4), 0.05, *prior);
  fill_beliefs<T>(Vec3<double>(0.52, 0.09, 0.41), 0.04, *post);
  auto pws = std::make_unique<adjust::PaperWorkspace<double, 13, 7, T>>();
  auto sws = std::make_unique<adjust::SensitivityWorkspace<double, 13, 7, T>>();
  auto a = std::make_unique<adjust::Adjustment<double, 13, 7, T>>();
  adjust::PaperSettings<double> ps;
  const int reps = std::max(31, 20000 / T);
  ts.push_back(T);
  paper.push_back(median_us(reps, [&] { (void)adjust::paper_adjust(*n, *prior, *post, ps, *pws, *a); }));
  const bool ok_p = a->status == adjust::AdjustStatus::ok;
  sens.push_back(median_us(reps, [&] { (void)adjust::sensitivity_adjust(*n, *cache, *prior, *post, *sws, *a); }));
  std::printf("  T = %4d  paper-form %9.2f us (%s)  sensitivity-form %9.2f us (%s)\n", T, paper.back(),
              ok_p ? "ok" : "FAILED", sens.back(), adjust::to_string(a->status));
}

double loglog_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0, my = 0;
  const double n = static_cast<double>(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += std::log(x[i]) / n;
    my += std::log(y[i]) / n;
  }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (std::log(x[i]) - mx) * (std::log(y[i]) - my);
    sxx += (std::log(x[i]) - mx) * (std::log(x[i]) - mx);
  }
  return sxy / sxx;
}

}  // namespace

int main() {
  panda_t100();
  std::printf("sweep over T (NX 13, NU 7):\n");
  std::vector<double> ts, paper, sens;
  sweep_point<25>(ts, paper, sens);
  sweep_point<50>(ts, paper, sens);
  sweep_point<100>(ts, paper, sens);
  sweep_point<200>(ts, paper, sens);
  sweep_point<400>(ts, paper, sens);
  sweep_point<800>(ts, paper, sens);
  std::printf("  log-log slope of time vs T: paper-form %.3f, sensitivity-form %.3f (linear = 1)\n",
              loglog_slope(ts, paper), loglog_slope(ts, sens));
  return 0;
}
