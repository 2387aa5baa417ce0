#pragma once
// Kullback-Leibler divergence between Gaussian beliefs (closed form, through Cholesky factors) and a
// variational approximation between Gaussian mixtures (Hershey & Olsen 2007).
//
// Gaussian, dimension N:
//   KL(P0 || P1) = 1/2 [ tr(S1^-1 S0) + (m1 - m0)^T S1^-1 (m1 - m0) - N + ln det S1 - ln det S0 ]
// With S0 = L0 L0^T, S1 = L1 L1^T: tr(S1^-1 S0) = ||L1^-1 L0||_F^2, the Mahalanobis term = ||L1^-1 (m1-m0)||^2,
// ln det S = 2 sum ln diag(L). No inverse is formed.
//
// Regularisation (near-singular covariances): each covariance is symmetrised, S = (S + S^T)/2. If its
// Cholesky factor fails or its smallest pivot^2 is below kRelativePivotFloor * (largest pivot^2), the
// jitter lambda I is added, lambda starting at kRelativeJitter * max(trace/N, kAbsoluteFloor) and growing
// x100 up to 6 times; the status is then `regularised`. The result is clamped at 0 from below (rounding).
// Equal inputs give exactly 0: both sides are factored identically, and forward substitution of L x = L
// is exact in IEEE arithmetic (a/a = 1, b - b*1 = 0), so L1^-1 L0 = I, the Mahalanobis term and the
// log-determinant ratio vanish bit-exactly.
//
// Mixtures (variational approximation, Hershey & Olsen 2007, eq. 20):
//   D_var(f || g) = sum_a pi_a ln( sum_a' pi_a' exp(-KL(f_a || f_a')) / sum_b w_b exp(-KL(f_a || g_b)) )
// exact for single components, zero for identical mixtures, not a bound (may be slightly negative for
// overlapping mixtures: it is clamped at 0, documented as such). Cost: K_f (K_f + K_g) Gaussian KLs.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>

#include "retro/belief/gaussian3.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

enum class KlStatus : std::uint8_t {
  ok = 0,
  regularised,    // a covariance needed jitter (documented above); the value is finite and >= 0
  invalid_input,  // non-finite numbers, a negative diagonal, invalid weights: value 0
  numerical,      // not positive definite even after the jitter budget: value 0
};

[[nodiscard]] constexpr const char* to_string(KlStatus s) noexcept {
  switch (s) {
    case KlStatus::ok: return "ok";
    case KlStatus::regularised: return "regularised";
    case KlStatus::invalid_input: return "invalid_input";
    case KlStatus::numerical: return "numerical";
  }
  return "unknown";
}

namespace detail {

template <typename Scalar>
inline constexpr Scalar kRelativePivotFloor = Scalar(1e-12);
template <typename Scalar>
inline constexpr Scalar kRelativeJitter = Scalar(1e-10);
template <typename Scalar>
inline constexpr Scalar kAbsoluteFloor = Scalar(1e-30);

// Cholesky factor of the symmetrised S with the jitter policy. Returns ok / regularised / invalid / numerical.
template <typename Scalar, int N>
[[nodiscard]] inline KlStatus regularised_cholesky(const Mat<Scalar, N, N>& S_in, Mat<Scalar, N, N>& L) noexcept {
  static_assert(is_fixed_dimension<N>, "fixed dimension required");
  if (!all_finite(S_in)) return KlStatus::invalid_input;
  Mat<Scalar, N, N> S = Scalar(0.5) * (S_in + S_in.transpose());
  for (int i = 0; i < N; ++i)
    if (S(i, i) < Scalar(0)) return KlStatus::invalid_input;
  const Scalar mean_diag = S.trace() / Scalar(N);
  Scalar lambda = kRelativeJitter<Scalar> * (mean_diag > kAbsoluteFloor<Scalar> ? mean_diag : kAbsoluteFloor<Scalar>);
  for (int attempt = 0; attempt <= 6; ++attempt) {
    Mat<Scalar, N, N> A = S;
    if (attempt > 0) A.diagonal().array() += lambda;
    const Eigen::LLT<Mat<Scalar, N, N>> llt(A);
    if (llt.info() == Eigen::Success) {
      L = llt.matrixL();
      const auto d2 = L.diagonal().array().square();
      if (all_finite(L) && d2.minCoeff() > kRelativePivotFloor<Scalar> * d2.maxCoeff()) {
        return attempt == 0 ? KlStatus::ok : KlStatus::regularised;
      }
    }
    if (attempt > 0) lambda *= Scalar(100);
  }
  L.setIdentity();
  return KlStatus::numerical;
}

template <typename Scalar, int N>
[[nodiscard]] inline Scalar kl_from_factors(const Vec<Scalar, N>& m0, const Mat<Scalar, N, N>& L0,
                                            const Vec<Scalar, N>& m1, const Mat<Scalar, N, N>& L1) noexcept {
  using std::log;
  Mat<Scalar, N, N> X = L0;
  L1.template triangularView<Eigen::Lower>().solveInPlace(X);  // L1^-1 L0
  Vec<Scalar, N> dm = m1 - m0;
  L1.template triangularView<Eigen::Lower>().solveInPlace(dm);
  Scalar logdet_ratio = Scalar(0);  // ln det S1 - ln det S0 = 2 sum ln(L1_ii / L0_ii)
  for (int i = 0; i < N; ++i) logdet_ratio += log(L1(i, i) / L0(i, i));
  const Scalar kl = Scalar(0.5) * (X.squaredNorm() + dm.squaredNorm() - Scalar(N)) + logdet_ratio;
  return kl > Scalar(0) ? kl : Scalar(0);
}

[[nodiscard]] constexpr KlStatus worse(KlStatus a, KlStatus b) noexcept {
  return static_cast<std::uint8_t>(a) > static_cast<std::uint8_t>(b) ? a : b;
}

}  // namespace detail

// KL(N(m0, S0) || N(m1, S1)) in dimension N. Failure modes: invalid_input (non-finite, negative
// variance) and numerical (not PD within the jitter budget) give value 0; regularised gives a finite
// value >= 0 for the jittered covariances.
template <typename Scalar, int N>
[[nodiscard]] inline Scalar kl_divergence(const Vec<Scalar, N>& m0, const Mat<Scalar, N, N>& S0, const Vec<Scalar, N>& m1,
                                          const Mat<Scalar, N, N>& S1, KlStatus& status) noexcept {
  static_assert(is_fixed_dimension<N>, "fixed dimension required");
  if (!all_finite(m0) || !all_finite(m1)) {
    status = KlStatus::invalid_input;
    return Scalar(0);
  }
  Mat<Scalar, N, N> L0, L1;
  const KlStatus s0 = detail::regularised_cholesky(S0, L0);
  const KlStatus s1 = detail::regularised_cholesky(S1, L1);
  status = detail::worse(s0, s1);
  if (status == KlStatus::invalid_input || status == KlStatus::numerical) return Scalar(0);
  const Scalar kl = detail::kl_from_factors(m0, L0, m1, L1);
  if (!is_finite(kl)) {
    status = KlStatus::numerical;
    return Scalar(0);
  }
  return kl;
}

// The shared contract: KL(p || q) between two position beliefs (the paper's D_KL(P'(o_t|obs) || P(o_t)),
// p = new posterior, q = old prior). Returns 0 on invalid input; use the overload with a status to tell.
template <typename Scalar>
[[nodiscard]] inline Scalar kl_divergence(const Gaussian3<Scalar>& p, const Gaussian3<Scalar>& q, KlStatus& status) noexcept {
  return kl_divergence<Scalar, 3>(p.mean, p.covariance, q.mean, q.covariance, status);
}
template <typename Scalar>
[[nodiscard]] inline Scalar kl_divergence(const Gaussian3<Scalar>& p, const Gaussian3<Scalar>& q) noexcept {
  KlStatus status;
  return kl_divergence(p, q, status);
}

// A Gaussian mixture with at most K components in dimension N (`count` used, weights summing to 1).
template <typename Scalar, int N, int K>
struct GaussianMixture {
  static_assert(is_fixed_dimension<N> && K >= 1, "fixed sizes required");
  int count = 0;
  std::array<Scalar, static_cast<std::size_t>(K)> weights{};
  std::array<Vec<Scalar, N>, static_cast<std::size_t>(K)> means{};
  std::array<Mat<Scalar, N, N>, static_cast<std::size_t>(K)> covariances{};
};

namespace detail {
template <typename Scalar, int N, int K>
[[nodiscard]] inline bool valid_weights(const GaussianMixture<Scalar, N, K>& f) noexcept {
  using std::abs;
  if (f.count < 1 || f.count > K) return false;
  Scalar sum = Scalar(0);
  for (int a = 0; a < f.count; ++a) {
    const Scalar w = f.weights[static_cast<std::size_t>(a)];
    if (!is_finite(w) || !(w > Scalar(0))) return false;
    sum += w;
  }
  return abs(sum - Scalar(1)) <= Scalar(1e-6);
}
}  // namespace detail

// Variational approximation D_var(f || g) (see the header comment). Failure modes: invalid_input (bad
// count/weights or component), numerical: value 0. Uses log-sum-exp, so large KLs do not underflow.
template <typename Scalar, int N, int KF, int KG>
[[nodiscard]] inline Scalar kl_divergence_variational(const GaussianMixture<Scalar, N, KF>& f,
                                                      const GaussianMixture<Scalar, N, KG>& g,
                                                      KlStatus& status) noexcept {
  using std::exp;
  using std::log;
  status = KlStatus::ok;
  if (!detail::valid_weights(f) || !detail::valid_weights(g)) {
    status = KlStatus::invalid_input;
    return Scalar(0);
  }
  std::array<Mat<Scalar, N, N>, static_cast<std::size_t>(KF)> Lf{};
  std::array<Mat<Scalar, N, N>, static_cast<std::size_t>(KG)> Lg{};
  for (int a = 0; a < f.count; ++a) {
    const auto i = static_cast<std::size_t>(a);
    if (!all_finite(f.means[i])) status = KlStatus::invalid_input;
    status = detail::worse(status, detail::regularised_cholesky(f.covariances[i], Lf[i]));
  }
  for (int b = 0; b < g.count; ++b) {
    const auto i = static_cast<std::size_t>(b);
    if (!all_finite(g.means[i])) status = KlStatus::invalid_input;
    status = detail::worse(status, detail::regularised_cholesky(g.covariances[i], Lg[i]));
  }
  if (status == KlStatus::invalid_input || status == KlStatus::numerical) return Scalar(0);
  Scalar total = Scalar(0);
  for (int a = 0; a < f.count; ++a) {
    const auto ia = static_cast<std::size_t>(a);
    // log sum_a' pi_a' exp(-KL(f_a||f_a')) and log sum_b w_b exp(-KL(f_a||g_b)), by log-sum-exp.
    std::array<Scalar, static_cast<std::size_t>(KF)> tf{};
    std::array<Scalar, static_cast<std::size_t>(KG)> tg{};
    Scalar mf = std::numeric_limits<Scalar>::lowest(), mg = mf;
    for (int c = 0; c < f.count; ++c) {
      const auto ic = static_cast<std::size_t>(c);
      tf[ic] = log(f.weights[ic]) - detail::kl_from_factors(f.means[ia], Lf[ia], f.means[ic], Lf[ic]);
      if (tf[ic] > mf) mf = tf[ic];
    }
    for (int b = 0; b < g.count; ++b) {
      const auto ib = static_cast<std::size_t>(b);
      tg[ib] = log(g.weights[ib]) - detail::kl_from_factors(f.means[ia], Lf[ia], g.means[ib], Lg[ib]);
      if (tg[ib] > mg) mg = tg[ib];
    }
    Scalar sf = Scalar(0), sg = Scalar(0);
    for (int c = 0; c < f.count; ++c) sf += exp(tf[static_cast<std::size_t>(c)] - mf);
    for (int b = 0; b < g.count; ++b) sg += exp(tg[static_cast<std::size_t>(b)] - mg);
    total += f.weights[ia] * ((mf + log(sf)) - (mg + log(sg)));
  }
  if (!is_finite(total)) {
    status = KlStatus::numerical;
    return Scalar(0);
  }
  return total > Scalar(0) ? total : Scalar(0);
}

}  // namespace retro::belief
