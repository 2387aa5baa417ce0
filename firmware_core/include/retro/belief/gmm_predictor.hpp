#pragma once
// Gaussian mixture regression (GMR) from flight features to the intercept, as the RETRO paper's GMM
// predictor. A joint GMM over (x, y) with K components (compile time), x in R^DX the features, y in R^DY
// the outputs, is fitted offline by EM (`retro fit-gmm`, host_tools/src/commands/fit_gmm.cpp) and
// loaded here from a plain array of numbers (the core does no I/O). Inference:
//   h_k(x) ∝ w_k N(x; mu_x,k, S_xx,k)                                 (log-sum-exp)
//   m_k(x) = mu_y,k + S_yx,k S_xx,k^-1 (x - mu_x,k),  C_k = S_yy,k - S_yx,k S_xx,k^-1 S_xy,k
//   E[y|x] = sum h_k m_k,  Cov[y|x] = sum h_k (C_k + m_k m_k^T) - E E^T   (moment matching)
//
// The shipped intercept predictor (InterceptGmm): x = the tracker's filtered (p, v) (DX = 6), y = (u1, u2,
// time to go) (DY = 3) where the intercept point is offset n + u1 e1 + u2 e2 on the plane stored in the file.
//
// Parameter array layout (what host_tools/data/gmm_intercept.txt holds, whitespace-separated numbers):
//   kGmmMagic, kGmmVersion, K_used, DX, DY,
//   plane normal n (3), plane offset (1), in-plane axis e1 (3), in-plane axis e2 (3),
//   then for each of the K_used components: weight, mean (DX+DY), covariance ((DX+DY)^2, row-major).
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>

#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/gaussian3.hpp"
#include "retro/core/finite.hpp"
#include "retro/core/fixed_types.hpp"

namespace retro::belief {

inline constexpr double kGmmMagic = 5171.0;
inline constexpr double kGmmVersion = 1.0;
inline constexpr int kGmmHeaderSize = 15;  // magic, version, K, DX, DY, n(3), offset, e1(3), e2(3)

enum class GmmStatus : std::uint8_t {
  ok = 0,
  out_of_distribution,  // prediction made, but x is far from every component (min Mahalanobis^2 > bound)
  invalid_input,        // non-finite features: outputs untouched
  not_loaded,           // model has no components
  bad_size,             // parameter array has the wrong length or dimensions
  bad_header,           // wrong magic/version or a degenerate plane
  bad_weight,           // weights not positive/finite (they are renormalised to sum 1)
  bad_covariance,       // a component covariance is not finite and positive definite
  numerical,
};

[[nodiscard]] constexpr const char* to_string(GmmStatus s) noexcept {
  switch (s) {
    case GmmStatus::ok: return "ok";
    case GmmStatus::out_of_distribution: return "out_of_distribution";
    case GmmStatus::invalid_input: return "invalid_input";
    case GmmStatus::not_loaded: return "not_loaded";
    case GmmStatus::bad_size: return "bad_size";
    case GmmStatus::bad_header: return "bad_header";
    case GmmStatus::bad_weight: return "bad_weight";
    case GmmStatus::bad_covariance: return "bad_covariance";
    case GmmStatus::numerical: return "numerical";
  }
  return "unknown";
}

template <typename Scalar, int K, int DX, int DY>
struct GmmRegressionModel {
  static_assert(K >= 1 && is_fixed_dimension<DX> && is_fixed_dimension<DY>, "fixed sizes required");
  static constexpr int kComponents = K;
  static constexpr int kInputs = DX;
  static constexpr int kOutputs = DY;
  static constexpr int kJoint = DX + DY;
  static constexpr std::size_t kParameterCount =
      static_cast<std::size_t>(kGmmHeaderSize) + static_cast<std::size_t>(K) * static_cast<std::size_t>(1 + kJoint + kJoint * kJoint);

  int count = 0;  // components in use (0: not loaded)
  std::array<Scalar, static_cast<std::size_t>(K)> log_norm{};                     // ln w - 1/2 ln det S_xx - DX/2 ln 2 pi
  std::array<Vec<Scalar, DX>, static_cast<std::size_t>(K)> mean_x{};
  std::array<Vec<Scalar, DY>, static_cast<std::size_t>(K)> mean_y{};
  std::array<Mat<Scalar, DX, DX>, static_cast<std::size_t>(K)> chol_xx{};         // lower Cholesky factor of S_xx
  std::array<Mat<Scalar, DY, DX>, static_cast<std::size_t>(K)> gain{};            // S_yx S_xx^-1
  std::array<Mat<Scalar, DY, DY>, static_cast<std::size_t>(K)> cov_y_given_x{};   // C_k
  Scalar ood_mahalanobis2 = Scalar(40);                 // out_of_distribution bound on min_k Mahalanobis^2
  // Output geometry of the intercept use (DY = 3): plane n . p = offset, in-plane axes e1, e2.
  Vec3<Scalar> plane_normal = Vec3<Scalar>(Scalar(1), Scalar(0), Scalar(0));
  Scalar plane_offset_m = Scalar(0);
  Vec3<Scalar> axis1 = Vec3<Scalar>(Scalar(0), Scalar(1), Scalar(0));
  Vec3<Scalar> axis2 = Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(1));
};

inline constexpr int kInterceptGmmComponents = 12;
template <typename Scalar>
using InterceptGmm = GmmRegressionModel<Scalar, kInterceptGmmComponents, 6, 3>;

// Load and precompute a model from `values[0..n)`. Failure modes: bad_size, bad_header, bad_weight,
// bad_covariance; `model` is left with count = 0 (not loaded) on any failure. O(K (DX+DY)^3), no heap.
template <typename Scalar, int K, int DX, int DY>
[[nodiscard]] inline GmmStatus gmm_load(const double* values, std::size_t n, GmmRegressionModel<Scalar, K, DX, DY>& model) noexcept {
  using std::log;
  using std::sqrt;
  using Model = GmmRegressionModel<Scalar, K, DX, DY>;
  constexpr int D = Model::kJoint;
  model.count = 0;
  if (values == nullptr || n < static_cast<std::size_t>(kGmmHeaderSize)) return GmmStatus::bad_size;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kGmmHeaderSize); ++i)
    if (!std::isfinite(values[i])) return GmmStatus::bad_header;
  if (values[0] != kGmmMagic || values[1] != kGmmVersion) return GmmStatus::bad_header;
  if (values[3] != double(DX) || values[4] != double(DY)) return GmmStatus::bad_size;
  if (!(values[2] >= 1.0) || !(values[2] <= double(K)) || values[2] != std::floor(values[2])) return GmmStatus::bad_size;
  const int count = static_cast<int>(values[2]);
  const std::size_t per = static_cast<std::size_t>(1 + D + D * D);
  if (n != static_cast<std::size_t>(kGmmHeaderSize) + static_cast<std::size_t>(count) * per) return GmmStatus::bad_size;
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(values[i])) return GmmStatus::bad_covariance;

  Model m;  // build into a local, publish on success
  m.ood_mahalanobis2 = model.ood_mahalanobis2;
  for (int a = 0; a < 3; ++a) {
    m.plane_normal(a) = static_cast<Scalar>(values[5 + a]);
    m.axis1(a) = static_cast<Scalar>(values[9 + a]);
    m.axis2(a) = static_cast<Scalar>(values[12 + a]);
  }
  m.plane_offset_m = static_cast<Scalar>(values[8]);
  const Scalar nn = m.plane_normal.norm();
  if (!(nn > Scalar(1e-9)) || !(m.axis1.norm() > Scalar(1e-9)) || !(m.axis2.norm() > Scalar(1e-9)))
    return GmmStatus::bad_header;
  Scalar weight_sum = Scalar(0);
  for (int c = 0; c < count; ++c) {
    const double w = values[static_cast<std::size_t>(kGmmHeaderSize) + static_cast<std::size_t>(c) * per];
    if (!(w > 0.0)) return GmmStatus::bad_weight;
    weight_sum += static_cast<Scalar>(w);
  }
  const Scalar half_log_2pi = Scalar(0.91893853320467274178);
  for (int c = 0; c < count; ++c) {
    const auto ci = static_cast<std::size_t>(c);
    const double* base = values + kGmmHeaderSize + static_cast<std::size_t>(c) * per;
    const Scalar w = static_cast<Scalar>(base[0]) / weight_sum;
    Vec<Scalar, D> mu;
    Mat<Scalar, D, D> S;
    for (int i = 0; i < D; ++i) mu(i) = static_cast<Scalar>(base[1 + i]);
    for (int i = 0; i < D; ++i)
      for (int j = 0; j < D; ++j) S(i, j) = static_cast<Scalar>(base[1 + D + i * D + j]);
    S = (Scalar(0.5) * (S + S.transpose())).eval();
    const Eigen::LLT<Mat<Scalar, D, D>> joint(S);  // the whole joint covariance must be PD
    if (joint.info() != Eigen::Success) return GmmStatus::bad_covariance;
    const Mat<Scalar, DX, DX> Sxx = S.template topLeftCorner<DX, DX>();
    const Mat<Scalar, DY, DX> Syx = S.template bottomLeftCorner<DY, DX>();
    const Mat<Scalar, DY, DY> Syy = S.template bottomRightCorner<DY, DY>();
    const Eigen::LLT<Mat<Scalar, DX, DX>> llt(Sxx);
    if (llt.info() != Eigen::Success) return GmmStatus::bad_covariance;
    m.mean_x[ci] = mu.template head<DX>();
    m.mean_y[ci] = mu.template tail<DY>();
    m.chol_xx[ci] = llt.matrixL();
    // gain = Syx Sxx^-1  <=>  Sxx gain^T = Sxy
    const Mat<Scalar, DX, DY> gainT = llt.solve(Mat<Scalar, DX, DY>(Syx.transpose()));
    m.gain[ci] = gainT.transpose();
    Mat<Scalar, DY, DY> C = Syy - m.gain[ci] * Syx.transpose();
    m.cov_y_given_x[ci] = Scalar(0.5) * (C + C.transpose());
    Scalar half_logdet = Scalar(0);
    for (int i = 0; i < DX; ++i) half_logdet += log(m.chol_xx[ci](i, i));
    m.log_norm[ci] = log(w) - half_logdet - Scalar(DX) * half_log_2pi;
    if (!all_finite(m.gain[ci]) || !all_finite(m.cov_y_given_x[ci]) || !is_finite(m.log_norm[ci]))
      return GmmStatus::bad_covariance;
  }
  m.count = count;
  model = m;
  return GmmStatus::ok;
}

// E[y|x] and Cov[y|x]. Failure modes: not_loaded, invalid_input (non-finite x), numerical: outputs
// untouched. out_of_distribution: outputs written (the mixture extrapolates; treat with care).
template <typename Scalar, int K, int DX, int DY>
[[nodiscard]] inline GmmStatus gmm_regress(const GmmRegressionModel<Scalar, K, DX, DY>& model, const Vec<Scalar, DX>& x,
                                           Vec<Scalar, DY>& mean, Mat<Scalar, DY, DY>& cov) noexcept {
  using std::exp;
  if (model.count < 1 || model.count > K) return GmmStatus::not_loaded;
  if (!all_finite(x)) return GmmStatus::invalid_input;
  std::array<Scalar, static_cast<std::size_t>(K)> logp{};
  Scalar best = std::numeric_limits<Scalar>::lowest();
  Scalar min_maha = std::numeric_limits<Scalar>::max();
  for (int c = 0; c < model.count; ++c) {
    const auto ci = static_cast<std::size_t>(c);
    Vec<Scalar, DX> z = x - model.mean_x[ci];
    model.chol_xx[ci].template triangularView<Eigen::Lower>().solveInPlace(z);
    const Scalar maha = z.squaredNorm();
    if (maha < min_maha) min_maha = maha;
    logp[ci] = model.log_norm[ci] - Scalar(0.5) * maha;
    if (logp[ci] > best) best = logp[ci];
  }
  Scalar total = Scalar(0);
  for (int c = 0; c < model.count; ++c) {
    const auto ci = static_cast<std::size_t>(c);
    logp[ci] = exp(logp[ci] - best);
    total += logp[ci];
  }
  Vec<Scalar, DY> mu = Vec<Scalar, DY>::Zero();
  Mat<Scalar, DY, DY> second = Mat<Scalar, DY, DY>::Zero();
  for (int c = 0; c < model.count; ++c) {
    const auto ci = static_cast<std::size_t>(c);
    const Scalar h = logp[ci] / total;
    Vec<Scalar, DY> mk = model.mean_y[ci];
    mk.noalias() += model.gain[ci] * (x - model.mean_x[ci]);
    mu += h * mk;
    second += h * (model.cov_y_given_x[ci] + mk * mk.transpose());
  }
  Mat<Scalar, DY, DY> C = second - mu * mu.transpose();
  C = (Scalar(0.5) * (C + C.transpose())).eval();
  if (!all_finite(mu) || !all_finite(C)) return GmmStatus::numerical;
  mean = mu;
  cov = C;
  return min_maha > model.ood_mahalanobis2 ? GmmStatus::out_of_distribution : GmmStatus::ok;
}

// The intercept on the model's plane from the tracker's filtered state (features (p, v) at d.t_s).
// Output as the tracker's CrossingPrediction: time_s = d.t_s + time to go; the point covariance is
// E Cov[u] E^T with E = [e1 e2] (in-plane, like the tracker's). velocity_m_s is the current filtered
// velocity (the GMM does not predict it). Failure: the tracker is not tracking -> not_loaded is not
// used; invalid_input is returned; other failures as gmm_regress. `out` written on ok/out_of_distribution.
template <typename Scalar>
[[nodiscard]] inline GmmStatus gmm_predict_intercept(const InterceptGmm<Scalar>& model, const BallTrackerData<Scalar>& d,
                                                     CrossingPrediction<Scalar>& out) noexcept {
  if (d.state != TrackState::tracking) return GmmStatus::invalid_input;
  Vec3<Scalar> mean;
  Mat3<Scalar> cov;
  const GmmStatus s = gmm_regress(model, Vec<Scalar, 6>(d.x), mean, cov);
  if (s != GmmStatus::ok && s != GmmStatus::out_of_distribution) return s;
  const Scalar nn = model.plane_normal.squaredNorm();
  Mat<Scalar, 3, 2> E;
  E.col(0) = model.axis1;
  E.col(1) = model.axis2;
  CrossingPrediction<Scalar> res;
  res.point.mean = model.plane_normal * (model.plane_offset_m / nn) + E * mean.template head<2>();
  res.point.covariance = E * cov.template topLeftCorner<2, 2>() * E.transpose();
  res.time_s = d.t_s + mean(2);
  res.time_variance_s2 = cov(2, 2);
  res.velocity_m_s = d.x.template tail<3>();
  out = res;
  return s;
}

}  // namespace retro::belief
