// Fuzz target: the scenario file parser of the simulator (parse_scenario in sim_hal/src/scenario.cpp,
// format docs/scenarios.md), and its writer.
//
// Input: YAML text (any bytes). Invariants besides ASan/UBSan and "never throws":
//   * a rejected text gives a message starting with the source name, and `out` is untouched;
//   * an accepted scenario has at least one throw and every number is finite and inside the range the
//     parser enforces (spot checks of each section);
//   * load(save(s)) == s bit for bit (scenario.hpp's promise for scenario_to_yaml): the text written
//     for an accepted scenario parses again, to exactly the same values, name included.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fuzz_support.hpp"
#include "retro/sim/scenario.hpp"

namespace {

using retro::sim::Scenario;

bool bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
template <typename V>
bool bits(const V& a, const V& b) {
  for (int i = 0; i < a.size(); ++i)
    if (!bits(a(i), b(i))) return false;
  return true;
}

bool same(const Scenario& a, const Scenario& b) {
  if (a.name != b.name || a.seed != b.seed || !bits(a.duration_s, b.duration_s) || !bits(a.initial_q, b.initial_q))
    return false;
  if (!bits(a.ball.mass_kg, b.ball.mass_kg) || !bits(a.ball.radius_m, b.ball.radius_m) ||
      !bits(a.ball.drag_coefficient, b.ball.drag_coefficient) || !bits(a.ball.air_density_kgpm3, b.ball.air_density_kgpm3) ||
      !bits(a.ball.gravity_mps2, b.ball.gravity_mps2))
    return false;
  const auto &ca = a.camera, &cb = b.camera;
  if (!bits(ca.rate_hz, cb.rate_hz) || !bits(ca.latency_s, cb.latency_s) || !bits(ca.noise_std_m, cb.noise_std_m) ||
      !bits(ca.dropout_probability, cb.dropout_probability) || !bits(ca.outlier_probability, cb.outlier_probability) ||
      !bits(ca.outlier_std_m, cb.outlier_std_m) || !bits(ca.first_exposure_s, cb.first_exposure_s))
    return false;
  const auto &ia = a.integrator, &ib = b.integrator;
  if (!bits(ia.relative_tolerance, ib.relative_tolerance) || !bits(ia.absolute_tolerance, ib.absolute_tolerance) ||
      !bits(ia.absolute_tolerance_velocity, ib.absolute_tolerance_velocity) ||
      !bits(ia.ball_relative_tolerance, ib.ball_relative_tolerance) || ia.max_steps_per_call != ib.max_steps_per_call ||
      ia.jacobian != ib.jacobian)
    return false;
  if (a.throws.size() != b.throws.size()) return false;
  for (std::size_t i = 0; i < a.throws.size(); ++i) {
    const auto &ta = a.throws[i], &tb = b.throws[i];
    if (!bits(ta.release_time_s, tb.release_time_s) || !bits(ta.position_m, tb.position_m) ||
        !bits(ta.velocity_mps, tb.velocity_mps) || !bits(ta.target_m, tb.target_m) ||
        !bits(ta.flight_time_s, tb.flight_time_s))
      return false;
  }
  return true;
}

void check_accepted(const Scenario& s) {
  RETRO_FUZZ_CHECK(!s.throws.empty());
  RETRO_FUZZ_CHECK(std::isfinite(s.duration_s) && s.duration_s > 0.0);
  RETRO_FUZZ_CHECK(s.initial_q.allFinite());
  RETRO_FUZZ_CHECK(s.ball.mass_kg > 0.0 && s.ball.radius_m > 0.0 && s.ball.drag_coefficient >= 0.0);
  RETRO_FUZZ_CHECK(std::isfinite(s.ball.mass_kg) && s.ball.gravity_mps2.allFinite());
  RETRO_FUZZ_CHECK(s.camera.rate_hz > 0.0 && s.camera.rate_hz <= 10000.0);
  RETRO_FUZZ_CHECK(s.camera.dropout_probability >= 0.0 && s.camera.dropout_probability <= 1.0);
  RETRO_FUZZ_CHECK(s.integrator.relative_tolerance > 0.0 && s.integrator.relative_tolerance < 1.0);
  RETRO_FUZZ_CHECK(s.integrator.max_steps_per_call >= 1);
  for (const auto& t : s.throws) {
    RETRO_FUZZ_CHECK(std::isfinite(t.release_time_s) && t.release_time_s >= 0.0);
    RETRO_FUZZ_CHECK(t.position_m.allFinite() && t.velocity_mps.allFinite() && t.target_m.allFinite());
    RETRO_FUZZ_CHECK(std::isfinite(t.flight_time_s) && t.flight_time_s >= 0.0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Scenario s;
  s.name = "untouched";
  const std::string err = retro::sim::parse_scenario(text, "fuzz.yaml", s);
  static const bool verbose = std::getenv("RETRO_FUZZ_VERBOSE") != nullptr;  // say why a seed is rejected
  if (verbose) std::fprintf(stderr, "%s\n", err.empty() ? "accepted" : err.c_str());
  if (!err.empty()) {
    RETRO_FUZZ_CHECK(err.rfind("fuzz.yaml", 0) == 0);
    RETRO_FUZZ_CHECK(s.name == "untouched" && s.throws.empty());
    return 0;
  }
  check_accepted(s);
  const std::string yaml = retro::sim::scenario_to_yaml(s);
  Scenario back;
  const std::string err2 = retro::sim::parse_scenario(yaml, "saved.yaml", back);
  if (!err2.empty()) std::fprintf(stderr, "re-parse failed: %s\n--- written ---\n%s", err2.c_str(), yaml.c_str());
  RETRO_FUZZ_CHECK(err2.empty());
  if (!same(s, back)) std::fprintf(stderr, "--- written ---\n%s", yaml.c_str());
  RETRO_FUZZ_CHECK(same(s, back));
  return 0;
}
