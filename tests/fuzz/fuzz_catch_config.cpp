// Fuzz target: the YAML catch configuration parser of the retro tool (parse_catch_config in
// host_tools/src/common/catch_config.cpp; the format is host_tools/configs/default.yaml).
//
// Input: YAML text (any bytes). Invariants besides ASan/UBSan and "never throws":
//   * a rejected text returns "<source>:..." and leaves the configuration untouched;
//   * an accepted one passes validate_settings, every number it can set is finite and inside the range
//     the parser documents (the spot checks below), r_min_m < r_max_m;
//   * parsing is a pure function of (text, starting configuration): the same text applied again over the
//     result succeeds and changes nothing (every given field overwrites, nothing accumulates).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz_support.hpp"
#include "retro_tools/catch_config.hpp"

namespace {

using retro::tools::CatchConfig;

bool in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

void check_accepted(const CatchConfig& c) {
  RETRO_FUZZ_CHECK(retro::control::validate_settings(c.controller));
  RETRO_FUZZ_CHECK(in(c.duration_s, 0.1, 60.0));
  const auto& k = c.controller;
  RETRO_FUZZ_CHECK(in(k.control_period_s, 1e-4, 0.01));
  RETRO_FUZZ_CHECK(k.q_home.allFinite());
  RETRO_FUZZ_CHECK(k.min_fused_observations >= 1 && k.min_fused_observations <= 1000);
  RETRO_FUZZ_CHECK(in(k.kl_threshold, 0.0, 1e9));
  RETRO_FUZZ_CHECK(k.tracking.kp.allFinite() && k.tracking.kd.allFinite());
  const auto& i = c.intercept;
  RETRO_FUZZ_CHECK(i.shoulder_m.allFinite() && i.rest_point_m.allFinite());
  RETRO_FUZZ_CHECK(in(i.r_min_m, 0.0, 2.0) && in(i.r_max_m, 0.0, 2.0) && i.r_min_m < i.r_max_m);
  RETRO_FUZZ_CHECK(in(i.scan_step_s, 1e-4, 0.1) && i.max_lead_s > 0.0);
  const auto& p = c.planner;
  RETRO_FUZZ_CHECK(p.weights.position > 0.0 && std::isfinite(p.weights.position));
  RETRO_FUZZ_CHECK(p.ddp.max_iterations >= 1 && p.ddp.line_search_steps >= 1 && p.ddp.line_search_steps <= 60);
  RETRO_FUZZ_CHECK(p.paper.eta > 0.0 && std::isfinite(p.paper.eta));
  const auto& t = c.tracker.settings;
  RETRO_FUZZ_CHECK(t.measurement_sigma_m > 0.0 && t.measurement_sigma_m <= 1.0);
  RETRO_FUZZ_CHECK(t.init_observations >= 3);
  RETRO_FUZZ_CHECK(in(c.sim.camera.rate_hz, 1.0, 1000.0) && in(c.sim.camera.dropout_probability, 0.0, 1.0));
  RETRO_FUZZ_CHECK(c.sim.plant.events.catch_radius_m > 0.0 && c.sim.plant.events.catch_radius_m <= 1.0);
  RETRO_FUZZ_CHECK(in(c.default_throw.release_time_s, 0.0, 10.0));
  RETRO_FUZZ_CHECK(c.default_throw.position_m.allFinite() && c.default_throw.velocity_mps.allFinite());
}

// The fields compared for "unchanged" / "the same" (a spread over every section of the file).
bool same(const CatchConfig& a, const CatchConfig& b) {
  return a.controller.method == b.controller.method && a.controller.command_interface == b.controller.command_interface &&
         a.duration_s == b.duration_s && a.seed == b.seed && a.controller.control_period_s == b.controller.control_period_s &&
         a.controller.q_home == b.controller.q_home && a.controller.tracking.kp == b.controller.tracking.kp &&
         a.controller.tracking.friction_compensation == b.controller.tracking.friction_compensation &&
         a.controller.kl_threshold == b.controller.kl_threshold && a.intercept.r_min_m == b.intercept.r_min_m &&
         a.intercept.r_max_m == b.intercept.r_max_m && a.intercept.shoulder_m == b.intercept.shoulder_m &&
         a.planner.weights.position == b.planner.weights.position && a.planner.ddp.max_iterations == b.planner.ddp.max_iterations &&
         a.planner.paper.metric == b.planner.paper.metric && a.planner.paper.eta == b.planner.paper.eta &&
         a.tracker.settings.gate_chi2 == b.tracker.settings.gate_chi2 &&
         a.tracker.settings.init_observations == b.tracker.settings.init_observations &&
         a.sim.camera.rate_hz == b.sim.camera.rate_hz && a.sim.plant.events.catch_radius_m == b.sim.plant.events.catch_radius_m &&
         a.default_throw.release_time_s == b.default_throw.release_time_s &&
         a.default_throw.velocity_mps == b.default_throw.velocity_mps;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const CatchConfig defaults = retro::tools::default_catch_config();
  CatchConfig c = defaults;
  const std::string err = retro::tools::parse_catch_config(text, "fuzz.yaml", c);
  static const bool verbose = std::getenv("RETRO_FUZZ_VERBOSE") != nullptr;  // say why a seed is rejected
  if (verbose) std::fprintf(stderr, "%s\n", err.empty() ? "accepted" : err.c_str());
  if (!err.empty()) {
    RETRO_FUZZ_CHECK(err.rfind("fuzz.yaml", 0) == 0);
    RETRO_FUZZ_CHECK(same(c, defaults));
    return 0;
  }
  check_accepted(c);
  CatchConfig again = c;
  RETRO_FUZZ_CHECK(retro::tools::parse_catch_config(text, "fuzz.yaml", again).empty());
  RETRO_FUZZ_CHECK(same(again, c));
  return 0;
}
