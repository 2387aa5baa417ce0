#pragma once
// Belief shift: the quantities of the paper that compare the posterior belief P'(o_t | obs) with the
// prior P(o_t) at every knot (docs/retro_math.md, sections 2-4):
//   KL_t      = D_KL(P'_t || P_t)                               (paper eq. KL, Algorithm 1 trigger)
//   dL_t      = E_P'[L_target] - E_P[L_target]                  (paper: delta L(t)), closed form
//             = 1/2 (mu - mu')^T W (2 p - mu - mu') + 1/2 tr(W (Sigma' - Sigma))
//   g_t       = d dL_t / d p = W (mu - mu')                      (independent of p: quadratic cost)
//   p(o_t)    = exp(-1/2 (mu' - mu)^T Sigma^-1 (mu' - mu))        in (0, 1], floored at p_min
//               (prior density at the posterior mean relative to the prior's peak)
#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <type_traits>

#include <Eigen/Cholesky>

#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/extent.hpp"
#include "retro/belief/gaussian3.hpp"
#include "retro/belief/kl_divergence.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"


namespace retro::adjust {

template <typename Scalar, int T>
using BeliefSpan = std::span<const belief::Gaussian3<Scalar>, static_cast<std::size_t>(T + 1)>;
// The same, as a parameter type that does not take part in template argument deduction, so that a
// std::array<Gaussian3, detail::extent<T + 1>> (or a BeliefTrajectory's array) converts implicitly when the other
// arguments fix Scalar and T.
template <typename Scalar, int T>
using BeliefArg = std::type_identity_t<BeliefSpan<Scalar, detail::extent<T>>>;
template <typename Scalar, int T>
using MutableBeliefArg =
    std::type_identity_t<std::span<belief::Gaussian3<Scalar>, static_cast<std::size_t>(T + 1)>>;

// Result of the Algorithm-1 trigger test over the horizon.
template <typename Scalar>
struct ShiftReport {
  AdjustStatus status = AdjustStatus::ok;
  Scalar max_kl = Scalar(0);  // max_t KL_t (nats)
  int argmax = 0;             // knot of the largest KL
  bool triggered = false;     // max_kl > threshold (false on failure)
};

namespace detail {

// Cholesky of a 3x3 covariance; false when not symmetric positive definite or not finite.
template <typename Scalar>
[[nodiscard]] inline bool factor_covariance(const Mat3<Scalar>& c, Eigen::LLT<Mat3<Scalar>>& llt) noexcept {
  if (!all_finite(c)) return false;
  using std::abs;
  const Scalar scale = c.cwiseAbs().maxCoeff();
  if (!(scale > Scalar(0))) return false;
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j)
      if (abs(c(i, j) - c(j, i)) > Scalar(1e-9) * scale) return false;
  llt.compute(c);
  if (llt.info() != Eigen::Success) return false;
  const Vec3<Scalar> d = llt.matrixL().toDenseMatrix().diagonal();
  return d.minCoeff() > Scalar(0) && all_finite(d);
}

template <typename Scalar>
[[nodiscard]] inline bool gaussian_valid(const belief::Gaussian3<Scalar>& g) noexcept {
  Eigen::LLT<Mat3<Scalar>> llt;
  return all_finite(g.mean) && factor_covariance(g.covariance, llt);
}

// KL(post || prior) from the belief module (retro/belief/kl_divergence.hpp, Cholesky closed form).
// Its `regularised` status (a near-singular covariance needed jitter) still gives a usable value.
template <typename Scalar>
[[nodiscard]] inline bool kl(const belief::Gaussian3<Scalar>& post, const belief::Gaussian3<Scalar>& prior,
                             Scalar& value) noexcept {
  belief::KlStatus st = belief::KlStatus::ok;
  value = belief::kl_divergence(post, prior, st);
  return st == belief::KlStatus::ok || st == belief::KlStatus::regularised;
}

}  // namespace detail

// KL_t = D_KL(posterior_t || prior_t) for t = 0..T into kl_out, and the trigger test max_t KL_t > threshold.
// Failure modes: invalid_settings (threshold < 0 or not finite), invalid_input (non-finite mean),
// covariance_not_positive. On failure kl_out is all zero and triggered is false.
template <typename Scalar, int T>
[[nodiscard]] ShiftReport<Scalar> detect_shift(BeliefSpan<Scalar, T> prior, BeliefSpan<Scalar, T> posterior,
                                               Scalar threshold, std::array<Scalar, detail::extent<T + 1>>& kl_out) noexcept {
  ShiftReport<Scalar> r;
  kl_out.fill(Scalar(0));
  if (!is_finite(threshold) || threshold < Scalar(0)) {
    r.status = AdjustStatus::invalid_settings;
    return r;
  }
  for (std::size_t i = 0; i <= static_cast<std::size_t>(T); ++i) {
    if (!all_finite(prior[i].mean) || !all_finite(posterior[i].mean)) {
      r.status = AdjustStatus::invalid_input;
      return r;
    }
    if (!detail::gaussian_valid(prior[i]) || !detail::gaussian_valid(posterior[i])) {
      r.status = AdjustStatus::covariance_not_positive;
      return r;
    }
  }
  for (std::size_t i = 0; i <= static_cast<std::size_t>(T); ++i) {
    Scalar k = Scalar(0);
    if (!detail::kl(posterior[i], prior[i], k)) {
      kl_out.fill(Scalar(0));
      r = ShiftReport<Scalar>{};
      r.status = AdjustStatus::covariance_not_positive;
      return r;
    }
    kl_out[i] = k;
    if (k > r.max_kl) {
      r.max_kl = k;
      r.argmax = static_cast<int>(i);
    }
  }
  if (!is_finite(r.max_kl)) {
    kl_out.fill(Scalar(0));
    r = ShiftReport<Scalar>{};
    r.status = AdjustStatus::invalid_input;
    return r;
  }
  r.triggered = r.max_kl > threshold;
  return r;
}

// dL_t in closed form (the expectation of a quadratic under a Gaussian: mean term + trace term).
template <typename Scalar>
[[nodiscard]] inline Scalar expected_cost_change(const Vec3<Scalar>& task_point, const Mat3<Scalar>& w,
                                                 const belief::Gaussian3<Scalar>& prior,
                                                 const belief::Gaussian3<Scalar>& post) noexcept {
  const Vec3<Scalar> dmu = prior.mean - post.mean;                     // mu - mu'
  const Vec3<Scalar> s = Scalar(2) * task_point - prior.mean - post.mean;  // 2p - mu - mu'
  const Mat3<Scalar> dsig = post.covariance - prior.covariance;
  return Scalar(0.5) * dmu.dot(w * s) + Scalar(0.5) * (w.cwiseProduct(dsig.transpose())).sum();
}

// p(o_t) = exp(-1/2 d^T Sigma^-1 d), d = mu' - mu, floored at p_min (> 0). Needs the prior factor.
template <typename Scalar>
[[nodiscard]] inline Scalar passive_probability(const belief::Gaussian3<Scalar>& prior,
                                                const belief::Gaussian3<Scalar>& post,
                                                const Eigen::LLT<Mat3<Scalar>>& prior_llt, Scalar p_min) noexcept {
  const Vec3<Scalar> d = post.mean - prior.mean;
  const Vec3<Scalar> y = prior_llt.matrixL().solve(d);
  using std::exp;
  const Scalar p = exp(Scalar(-0.5) * y.squaredNorm());
  return p > p_min ? p : p_min;
}

}  // namespace retro::adjust
