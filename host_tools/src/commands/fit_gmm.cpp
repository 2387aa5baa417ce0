// `retro fit-gmm`: fit the GMM intercept predictor (firmware_core/include/retro/belief/gmm_predictor.hpp)
// by expectation-maximisation on a library of simulated throws, and write its parameter file.
//
// The library: seeded random throws towards the robot (retro_tools/ball_flight_sim.hpp: adaptive
// Dormand-Prince flight with gravity and quadratic drag), seen by a 100 Hz camera with 3 mm noise, 5%
// dropouts and 1% outliers, tracked by the core BallTracker. Each sample pairs the tracker's filtered
// state (p, v) at some time of the flight with the true crossing of the intercept plane x = plane_x:
// (y, z, time to go). Fitting: EM on the standardised 9-D joint data, k-means++ seeding, covariance
// floor reg * I (standardised units), stop on relative log-likelihood change < tol.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/gmm_predictor.hpp"
#include "retro_tools/ball_flight_sim.hpp"
#include "retro_tools/atomic_file.hpp"
#include "retro_tools/command.hpp"
#include "retro_tools/progress.hpp"
#include "retro_tools/number_file.hpp"

namespace {

namespace rb = retro::belief;
namespace rt = retro::tools;

constexpr int kDX = 6;
constexpr int kDY = 3;
constexpr int kD = kDX + kDY;
using Sample = Eigen::Matrix<double, kD, 1>;
using Cov = Eigen::Matrix<double, kD, kD>;

struct Library {
  std::vector<Sample> samples;
  int throws_used = 0;
};

Library make_library(int throws, int per_throw, double plane_x, double min_time_to_go, std::uint64_t seed,
                     rt::ProgressLine& progress) {
  std::mt19937_64 rng(seed);
  rb::BallTrackerModel<double> model;
  rt::FlightParams flight;
  flight.drag_k = model.ball.drag_k();
  rt::ThrowSpec spec;
  rt::CameraSpec cam;
  cam.dropout_probability = 0.05;
  cam.outlier_probability = 0.01;
  Library lib;
  for (int i = 0; i < throws; ++i) {
    progress.update(static_cast<std::uint64_t>(i));
    const rt::Throw th = rt::sample_throw(spec, flight, rng);
    double t_cross = 0.0;
    rt::FlightState x_cross;
    if (!rt::flight_crossing(flight, th.x0, Eigen::Vector3d::UnitX(), plane_x, -1, 3.0, t_cross, x_cross)) continue;
    const auto frames = rt::observe_flight(flight, th, cam, t_cross, rng);
    rb::BallTrackerData<double> data;
    std::vector<Sample> candidates;
    for (const auto& f : frames) {
      rb::Observation<double> o{f.t_s, f.position_m, f.valid};
      const auto st = rb::tracker_update(model, data, o);
      if ((st == rb::TrackerStatus::ok || st == rb::TrackerStatus::track_started) && t_cross - f.t_s >= min_time_to_go) {
        Sample s;
        s.head<kDX>() = data.x;
        s(6) = x_cross(1);
        s(7) = x_cross(2);
        s(8) = t_cross - data.t_s;
        candidates.push_back(s);
      }
    }
    if (candidates.empty()) continue;
    ++lib.throws_used;
    std::shuffle(candidates.begin(), candidates.end(), rng);
    const int take = std::min<int>(per_throw, static_cast<int>(candidates.size()));
    for (int j = 0; j < take; ++j) lib.samples.push_back(candidates[static_cast<std::size_t>(j)]);
  }
  progress.finish(static_cast<std::uint64_t>(throws));
  return lib;
}

struct Component {
  double weight;
  Sample mean;
  Cov cov;
};

double log_gauss(const Sample& x, const Sample& mean, const Eigen::LLT<Cov>& llt) {
  const Sample z = llt.matrixL().solve(x - mean);
  double half_logdet = 0.0;
  for (int i = 0; i < kD; ++i) half_logdet += std::log(llt.matrixL()(i, i));
  return -0.5 * z.squaredNorm() - half_logdet - 0.5 * kD * std::log(2.0 * M_PI);
}

// EM on standardised data. Returns the final mean log-likelihood per sample (standardised units).
double fit_em(const std::vector<Sample>& data, int K, int max_iter, double reg, double tol, std::mt19937_64& rng,
              std::vector<Component>& comps, int& iterations, rt::ProgressLine& progress) {
  const std::size_t N = data.size();
  // k-means++ seeding
  std::vector<Sample> centres;
  std::uniform_int_distribution<std::size_t> pick(0, N - 1);
  centres.push_back(data[pick(rng)]);
  std::vector<double> d2(N, std::numeric_limits<double>::max());
  while (static_cast<int>(centres.size()) < K) {
    double total = 0.0;
    for (std::size_t n = 0; n < N; ++n) {
      d2[n] = std::min(d2[n], (data[n] - centres.back()).squaredNorm());
      total += d2[n];
    }
    std::uniform_real_distribution<double> u(0.0, total);
    double r = u(rng);
    std::size_t chosen = N - 1;
    for (std::size_t n = 0; n < N; ++n) {
      r -= d2[n];
      if (r <= 0) {
        chosen = n;
        break;
      }
    }
    centres.push_back(data[chosen]);
  }
  // Responsibilities from hard assignment to the nearest centre.
  std::vector<Eigen::VectorXd> resp(N, Eigen::VectorXd::Zero(K));
  for (std::size_t n = 0; n < N; ++n) {
    int best = 0;
    for (int k = 1; k < K; ++k)
      if ((data[n] - centres[static_cast<std::size_t>(k)]).squaredNorm() <
          (data[n] - centres[static_cast<std::size_t>(best)]).squaredNorm())
        best = k;
    resp[n](best) = 1.0;
  }
  comps.assign(static_cast<std::size_t>(K), Component{});
  double prev = -std::numeric_limits<double>::infinity(), ll = prev;
  iterations = 0;
  for (int it = 0; it < max_iter; ++it) {
    progress.update(static_cast<std::uint64_t>(it));  // of the budget: EM usually stops earlier (tol)
    // M step
    for (int k = 0; k < K; ++k) {
      double nk = 0.0;
      Sample mu = Sample::Zero();
      for (std::size_t n = 0; n < N; ++n) {
        nk += resp[n](k);
        mu += resp[n](k) * data[n];
      }
      auto& c = comps[static_cast<std::size_t>(k)];
      if (nk < 1e-8) {  // dead component: re-seed at a random sample
        c.weight = 1e-6;
        c.mean = data[pick(rng)];
        c.cov = Cov::Identity();
        continue;
      }
      mu /= nk;
      Cov S = Cov::Zero();
      for (std::size_t n = 0; n < N; ++n) {
        const Sample dlt = data[n] - mu;
        S.noalias() += resp[n](k) * dlt * dlt.transpose();
      }
      S /= nk;
      S.diagonal().array() += reg;
      c.weight = nk / static_cast<double>(N);
      c.mean = mu;
      c.cov = 0.5 * (S + S.transpose());
    }
    // E step
    std::vector<Eigen::LLT<Cov>> llts;
    for (const auto& c : comps) llts.emplace_back(c.cov);
    ll = 0.0;
    for (std::size_t n = 0; n < N; ++n) {
      Eigen::VectorXd lp(K);
      for (int k = 0; k < K; ++k)
        lp(k) = std::log(comps[static_cast<std::size_t>(k)].weight) +
                log_gauss(data[n], comps[static_cast<std::size_t>(k)].mean, llts[static_cast<std::size_t>(k)]);
      const double m = lp.maxCoeff();
      const double lse = m + std::log((lp.array() - m).exp().sum());
      resp[n] = (lp.array() - lse).exp();
      ll += lse;
    }
    ll /= static_cast<double>(N);
    iterations = it + 1;
    if (std::abs(ll - prev) < tol * (1.0 + std::abs(ll))) break;
    prev = ll;
  }
  progress.finish(static_cast<std::uint64_t>(iterations));
  return ll;
}

int run_fit_gmm(int argc, char** argv) {
  CLI::App app{"Fit the GMM intercept predictor by EM on simulated throws and write its parameter file",
               "retro fit-gmm"};
  int throws = 3000, per_throw = 12, components = rb::kInterceptGmmComponents, max_iter = 300, validate = 500;
  std::uint64_t seed = 1;
  double plane_x = 0.45, min_ttg = 0.02, reg = 1e-4, tol = 1e-7;
  std::string out_path;
  bool progress = false;
  app.add_option("--out", out_path, "parameter file to write (atomically: unique temporary, fsync, rename)")->required();
  app.add_flag("--progress", progress,
               "progress lines on stderr (library throws, EM iterations of the budget: done/total, rate, time left) "
               "even when stderr is not a terminal");
  app.add_option("--throws", throws, "simulated throws in the library")->check(CLI::Range(10, 1000000));
  app.add_option("--samples-per-throw", per_throw, "tracker states sampled per throw")->check(CLI::Range(1, 1000));
  app.add_option("--components", components, "mixture components (<= compiled-in kInterceptGmmComponents)")
      ->check(CLI::Range(1, rb::kInterceptGmmComponents));
  app.add_option("--iterations", max_iter, "EM iteration budget")->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "seed of the throw library and of the EM initialisation");
  app.add_option("--plane-x", plane_x, "intercept plane x = plane_x (m, robot base frame)")->check(CLI::Range(-2.0, 2.0));
  app.add_option("--min-time-to-go", min_ttg, "only sample states at least this long before the crossing (s)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--reg", reg, "covariance floor added to each diagonal, in standardised units")
      ->check(CLI::Range(1e-12, 1.0));
  app.add_option("--tol", tol, "relative log-likelihood change that stops EM")->check(CLI::Range(1e-14, 1.0));
  app.add_option("--validate-throws", validate, "fresh throws (seed + 1) for the held-out error report")
      ->check(CLI::Range(0, 1000000));
  CLI11_PARSE(app, argc, argv);

  rt::ProgressLine library_line("retro fit-gmm: library", "throws", static_cast<std::uint64_t>(throws), progress);
  const Library lib = make_library(throws, per_throw, plane_x, min_ttg, seed, library_line);
  if (static_cast<int>(lib.samples.size()) < 20 * components) {
    std::fprintf(stderr, "retro fit-gmm: only %zu samples for %d components (--throws too small)\n",
                 lib.samples.size(), components);
    return 1;
  }
  // Standardise.
  Sample mean = Sample::Zero(), scale = Sample::Zero();
  for (const auto& s : lib.samples) mean += s;
  mean /= static_cast<double>(lib.samples.size());
  for (const auto& s : lib.samples) scale += (s - mean).cwiseAbs2();
  scale = (scale / static_cast<double>(lib.samples.size())).cwiseSqrt();
  std::vector<Sample> z;
  z.reserve(lib.samples.size());
  for (const auto& s : lib.samples) z.push_back((s - mean).cwiseQuotient(scale));
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
  std::vector<Component> comps;
  int iterations = 0;
  rt::ProgressLine em_line("retro fit-gmm: EM", "iterations", static_cast<std::uint64_t>(max_iter), progress);
  const double ll = fit_em(z, components, max_iter, reg, tol, rng, comps, iterations, em_line);

  // Parameter array in the core's layout, back in physical units.
  std::vector<double> values = {rb::kGmmMagic, rb::kGmmVersion, double(components), double(kDX), double(kDY),
                                1.0, 0.0, 0.0, plane_x, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  for (const auto& c : comps) {
    values.push_back(c.weight);
    const Sample mu = c.mean.cwiseProduct(scale) + mean;
    const Cov S = scale.asDiagonal() * c.cov * scale.asDiagonal();
    for (int i = 0; i < kD; ++i) values.push_back(mu(i));
    for (int i = 0; i < kD; ++i)
      for (int j = 0; j < kD; ++j) values.push_back(S(i, j));
  }
  auto model = std::make_unique<rb::InterceptGmm<double>>();
  const auto load = rb::gmm_load(values.data(), values.size(), *model);
  if (load != rb::GmmStatus::ok) {
    std::fprintf(stderr, "retro fit-gmm: fitted model does not load: %s\n", rb::to_string(load));
    return 2;
  }
  // Held-out report on fresh throws: RMS error of the point and of the time to go, and mean normalised error.
  nlohmann::json report;
  if (validate > 0) {
    rt::ProgressLine validate_line("retro fit-gmm: held-out throws", "throws", static_cast<std::uint64_t>(validate),
                                   progress);
    const Library val = make_library(validate, per_throw, plane_x, min_ttg, seed + 1, validate_line);
    double se_point = 0.0, se_time = 0.0, nees = 0.0;
    std::size_t n = 0;
    for (const auto& s : val.samples) {
      Eigen::Matrix<double, 3, 1> m;
      Eigen::Matrix<double, 3, 3> C;
      const auto st = rb::gmm_regress(*model, Eigen::Matrix<double, 6, 1>(s.head<6>()), m, C);
      if (st != rb::GmmStatus::ok && st != rb::GmmStatus::out_of_distribution) continue;
      const Eigen::Vector3d e = m - s.tail<3>();
      se_point += e.head<2>().squaredNorm();
      se_time += e(2) * e(2);
      nees += e.dot(C.ldlt().solve(e));
      ++n;
    }
    if (n > 0) {
      report["heldout_samples"] = n;
      report["heldout_rms_point_error_m"] = std::sqrt(se_point / double(n));
      report["heldout_rms_time_error_s"] = std::sqrt(se_time / double(n));
      report["heldout_mean_nees_3dof"] = nees / double(n);
    }
  }
  std::ostringstream f;
  f << "# retro GMM intercept predictor (firmware_core/include/retro/belief/gmm_predictor.hpp layout)\n";
  f << "# generated by: retro fit-gmm";
  for (int i = 1; i < argc; ++i) f << ' ' << argv[i];
  f << "\n# throws " << lib.throws_used << ", samples " << lib.samples.size() << ", EM iterations " << iterations
    << ", mean log-likelihood (standardised) " << ll << "\n";
  f << "# magic version K DX DY | plane normal, offset | axis1 | axis2\n";
  char buf[64];
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", values[i]);
    f << buf;
    const bool end_header = (i + 1 == static_cast<std::size_t>(rb::kGmmHeaderSize));
    const bool end_comp = i + 1 > static_cast<std::size_t>(rb::kGmmHeaderSize) &&
                          (i + 1 - static_cast<std::size_t>(rb::kGmmHeaderSize)) % (1 + kD + kD * kD) == 0;
    f << ((end_header || end_comp) ? "\n" : " ");
    if (end_header) f << "# per component: weight, mean (9), covariance (81, row-major)\n";
  }
  if (const std::string err = rt::write_file_atomically(out_path, f.str()); !err.empty()) {
    std::fprintf(stderr, "retro fit-gmm: --out %s\n", err.c_str());
    return 1;
  }
  report["out"] = out_path;
  report["throws"] = lib.throws_used;
  report["samples"] = lib.samples.size();
  report["components"] = components;
  report["em_iterations"] = iterations;
  report["mean_log_likelihood_standardised"] = ll;
  report["seed"] = seed;
  report["plane_x_m"] = plane_x;
  std::printf("%s\n", report.dump(2).c_str());
  return 0;
}

}  // namespace

// Registered as "fit-gmm" (the macro would stringify the identifier to "fit_gmm").
namespace {
[[maybe_unused]] const bool retro_tool_registered_fit_gmm = ::retro::tools::register_command(
    {"fit-gmm", "Fit the GMM intercept predictor (EM on simulated throws)", run_fit_gmm});
}
