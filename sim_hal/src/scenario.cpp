#include "retro/sim/scenario.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "retro/sim/sim_random.hpp"

namespace retro::sim {

namespace {

// A parse failure with its location; thrown inside this file only, converted to a message at the API.
struct ScenarioError {
  std::string field;
  std::string problem;
  YAML::Mark mark;
};

[[noreturn]] void fail(const YAML::Node& n, const std::string& field, const std::string& problem) {
  throw ScenarioError{field, problem, n.Mark()};
}

double as_double(const YAML::Node& n, const std::string& field) {
  if (!n.IsScalar()) fail(n, field, "expected a number");
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(n, field, "expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v)) fail(n, field, "must be finite");
  return v;
}

std::uint64_t as_u64(const YAML::Node& n, const std::string& field) {
  if (!n.IsScalar()) fail(n, field, "expected a non-negative integer");
  const std::string& s = n.Scalar();
  std::uint64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) fail(n, field, "expected a non-negative integer, got '" + s + "'");
  return v;
}

bool as_bool(const YAML::Node& n, const std::string& field) {
  if (!n.IsScalar()) fail(n, field, "expected true or false");
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(n, field, "expected true or false, got '" + n.Scalar() + "'");
  }
}

template <int N>
Eigen::Matrix<double, N, 1> as_vec(const YAML::Node& n, const std::string& field) {
  if (!n.IsSequence() || n.size() != static_cast<std::size_t>(N))
    fail(n, field, "expected a sequence of " + std::to_string(N) + " numbers");
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v(i) = as_double(n[static_cast<std::size_t>(i)], field + "[" + std::to_string(i) + "]");
  return v;
}

// Visit the keys of a mapping; unknown keys are an error (a typo must not be silently ignored).
void for_fields(const YAML::Node& map, const std::string& where,
                const std::map<std::string, std::function<void(const YAML::Node&, const std::string&)>>& handlers) {
  if (!map.IsMap()) fail(map, where.empty() ? "(top level)" : where, "expected a mapping of fields");
  for (const auto& kv : map) {
    const std::string key = kv.first.as<std::string>();
    const std::string field = where.empty() ? key : where + "." + key;
    const auto it = handlers.find(key);
    if (it == handlers.end()) fail(kv.first, field, "unknown field");
    it->second(kv.second, field);
  }
}

void check(bool ok, const YAML::Node& n, const std::string& field, const std::string& problem) {
  if (!ok) fail(n, field, problem);
}

BallThrow parse_throw(const YAML::Node& n, const std::string& where) {
  BallThrow t;
  bool have_p = false, have_v = false;
  for_fields(n, where,
             {{"release_time_s",
               [&](const YAML::Node& x, const std::string& f) {
                 t.release_time_s = as_double(x, f);
                 check(t.release_time_s >= 0.0, x, f, "must be >= 0");
               }},
              {"position_m",
               [&](const YAML::Node& x, const std::string& f) {
                 t.position_m = as_vec<3>(x, f);
                 have_p = true;
               }},
              {"velocity_mps",
               [&](const YAML::Node& x, const std::string& f) {
                 t.velocity_mps = as_vec<3>(x, f);
                 have_v = true;
               }},
              {"target_m", [&](const YAML::Node& x, const std::string& f) { t.target_m = as_vec<3>(x, f); }},
              {"flight_time_s", [&](const YAML::Node& x, const std::string& f) {
                 t.flight_time_s = as_double(x, f);
                 check(t.flight_time_s >= 0.0, x, f, "must be >= 0");
               }}});
  if (!have_p) fail(n, where + ".position_m", "missing (required)");
  if (!have_v) fail(n, where + ".velocity_mps", "missing (required)");
  return t;
}

void positive(double v, const YAML::Node& x, const std::string& f) { check(v > 0.0, x, f, "must be > 0"); }
void nonneg(double v, const YAML::Node& x, const std::string& f) { check(v >= 0.0, x, f, "must be >= 0"); }
void probability(double v, const YAML::Node& x, const std::string& f) {
  check(v >= 0.0 && v <= 1.0, x, f, "must be in [0, 1]");
}

void parse_root(const YAML::Node& root, Scenario& s) {
  bool have_format = false, have_throws = false;
  for_fields(
      root, "",
      {{"format",
        [&](const YAML::Node& x, const std::string& f) {
          if (!x.IsScalar() || x.Scalar() != kScenarioFormat)
            fail(x, f, std::string("expected '") + kScenarioFormat + "'");
          have_format = true;
        }},
       {"name",
        [&](const YAML::Node& x, const std::string& f) {
          if (!x.IsScalar()) fail(x, f, "expected a string");
          s.name = x.Scalar();
        }},
       {"seed", [&](const YAML::Node& x, const std::string& f) { s.seed = as_u64(x, f); }},
       {"duration_s",
        [&](const YAML::Node& x, const std::string& f) {
          s.duration_s = as_double(x, f);
          positive(s.duration_s, x, f);
        }},
       {"initial_q", [&](const YAML::Node& x, const std::string& f) { s.initial_q = as_vec<7>(x, f); }},
       {"ball",
        [&](const YAML::Node& x, const std::string& f) {
          for_fields(x, f,
                     {{"mass_kg",
                       [&](const YAML::Node& y, const std::string& g) {
                         s.ball.mass_kg = as_double(y, g);
                         positive(s.ball.mass_kg, y, g);
                       }},
                      {"radius_m",
                       [&](const YAML::Node& y, const std::string& g) {
                         s.ball.radius_m = as_double(y, g);
                         positive(s.ball.radius_m, y, g);
                       }},
                      {"drag_coefficient",
                       [&](const YAML::Node& y, const std::string& g) {
                         s.ball.drag_coefficient = as_double(y, g);
                         nonneg(s.ball.drag_coefficient, y, g);
                       }},
                      {"air_density_kgpm3",
                       [&](const YAML::Node& y, const std::string& g) {
                         s.ball.air_density_kgpm3 = as_double(y, g);
                         nonneg(s.ball.air_density_kgpm3, y, g);
                       }},
                      {"gravity_mps2",
                       [&](const YAML::Node& y, const std::string& g) { s.ball.gravity_mps2 = as_vec<3>(y, g); }}});
        }},
       {"camera",
        [&](const YAML::Node& x, const std::string& f) {
          auto& c = s.camera;
          for_fields(x, f,
                     {{"rate_hz",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.rate_hz = as_double(y, g);
                         check(c.rate_hz > 0.0 && c.rate_hz <= 10000.0, y, g, "must be in (0, 10000]");
                       }},
                      {"latency_s",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.latency_s = as_double(y, g);
                         nonneg(c.latency_s, y, g);
                       }},
                      {"noise_std_m",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.noise_std_m = as_double(y, g);
                         nonneg(c.noise_std_m, y, g);
                       }},
                      {"dropout_probability",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.dropout_probability = as_double(y, g);
                         probability(c.dropout_probability, y, g);
                       }},
                      {"outlier_probability",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.outlier_probability = as_double(y, g);
                         probability(c.outlier_probability, y, g);
                       }},
                      {"outlier_std_m",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.outlier_std_m = as_double(y, g);
                         nonneg(c.outlier_std_m, y, g);
                       }},
                      {"first_exposure_s", [&](const YAML::Node& y, const std::string& g) {
                         c.first_exposure_s = as_double(y, g);
                         nonneg(c.first_exposure_s, y, g);
                       }}});
        }},
       {"integrator",
        [&](const YAML::Node& x, const std::string& f) {
          auto& c = s.integrator;
          for_fields(x, f,
                     {{"relative_tolerance",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.relative_tolerance = as_double(y, g);
                         check(c.relative_tolerance > 0.0 && c.relative_tolerance < 1.0, y, g, "must be in (0, 1)");
                       }},
                      {"absolute_tolerance",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.absolute_tolerance = as_double(y, g);
                         positive(c.absolute_tolerance, y, g);
                       }},
                      {"absolute_tolerance_velocity",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.absolute_tolerance_velocity = as_double(y, g);
                         positive(c.absolute_tolerance_velocity, y, g);
                       }},
                      {"ball_relative_tolerance",
                       [&](const YAML::Node& y, const std::string& g) {
                         c.ball_relative_tolerance = as_double(y, g);
                         check(c.ball_relative_tolerance >= 0.0 && c.ball_relative_tolerance < 1.0, y, g,
                               "must be in [0, 1)");
                       }},
                      {"max_steps_per_call",
                       [&](const YAML::Node& y, const std::string& g) {
                         const std::uint64_t v = as_u64(y, g);
                         check(v >= 1 && v < (1ull << 31), y, g, "must be in [1, 2^31)");
                         c.max_steps_per_call = static_cast<long>(v);
                       }},
                      {"analytic_jacobian", [&](const YAML::Node& y, const std::string& g) {
                         c.jacobian = as_bool(y, g) ? JacobianKind::analytic : JacobianKind::difference_quotient;
                       }}});
        }},
       {"throws", [&](const YAML::Node& x, const std::string& f) {
          if (!x.IsSequence() || x.size() == 0) fail(x, f, "expected a non-empty sequence of throws");
          s.throws.clear();
          for (std::size_t i = 0; i < x.size(); ++i) s.throws.push_back(parse_throw(x[i], f + "[" + std::to_string(i) + "]"));
          have_throws = true;
        }}});
  if (!have_format) fail(root, "format", std::string("missing (required: '") + kScenarioFormat + "')");
  if (!have_throws) fail(root, "throws", "missing (required)");
}

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, r.ptr);
  // Keep it a YAML float (1 -> 1.0 is not needed: yaml-cpp's as<double> reads "1"), but make sure
  // exponents stay readable.
  return s;
}

template <int N>
std::string vec(const Eigen::Matrix<double, N, 1>& v) {
  std::string s = "[";
  for (int i = 0; i < N; ++i) {
    if (i) s += ", ";
    s += num(v(i));
  }
  return s + "]";
}

std::string quoted(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') r += '\\';
    if (c == '\n') {
      r += "\\n";
      continue;
    }
    r += c;
  }
  return r + "\"";
}

}  // namespace

SimConfig Scenario::apply(const SimConfig& base) const {
  SimConfig c = base;
  c.plant.ball = ball;
  c.plant.integrator = integrator;
  c.camera.rate_hz = camera.rate_hz;
  c.camera.latency_s = camera.latency_s;
  c.camera.noise_std_m = camera.noise_std_m;
  c.camera.dropout_probability = camera.dropout_probability;
  c.camera.outlier_probability = camera.outlier_probability;
  c.camera.outlier_std_m = camera.outlier_std_m;
  c.camera.first_exposure_s = camera.first_exposure_s;
  c.seed = seed;
  return c;
}

std::string parse_scenario(const std::string& text, const std::string& source, Scenario& out) {
  Scenario s;
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root || root.IsNull()) return source + ":1:1: (top level): empty scenario file";
    parse_root(root, s);
  } catch (const ScenarioError& e) {
    return source + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.field +
           ": " + e.problem;
  } catch (const YAML::Exception& e) {
    return source + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
           ": YAML syntax: " + e.msg;
  } catch (const std::exception& e) {
    return source + ": " + e.what();
  }
  out = std::move(s);
  return {};
}

std::string load_scenario(const std::string& path, Scenario& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return path + ": cannot open scenario file";
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return path + ": read error";
  return parse_scenario(ss.str(), path, out);
}

std::string scenario_to_yaml(const Scenario& s) {
  std::string y;
  y += "# retro scenario (docs/scenarios.md). Numbers are exact (shortest round-trip form).\n";
  y += std::string("format: ") + kScenarioFormat + "\n";
  y += "name: " + quoted(s.name) + "\n";
  y += "seed: " + std::to_string(s.seed) + "\n";
  y += "duration_s: " + num(s.duration_s) + "\n";
  y += "initial_q: " + vec<7>(s.initial_q) + "\n";
  y += "ball:\n";
  y += "  mass_kg: " + num(s.ball.mass_kg) + "\n";
  y += "  radius_m: " + num(s.ball.radius_m) + "\n";
  y += "  drag_coefficient: " + num(s.ball.drag_coefficient) + "\n";
  y += "  air_density_kgpm3: " + num(s.ball.air_density_kgpm3) + "\n";
  y += "  gravity_mps2: " + vec<3>(s.ball.gravity_mps2) + "\n";
  y += "camera:\n";
  y += "  rate_hz: " + num(s.camera.rate_hz) + "\n";
  y += "  latency_s: " + num(s.camera.latency_s) + "\n";
  y += "  noise_std_m: " + num(s.camera.noise_std_m) + "\n";
  y += "  dropout_probability: " + num(s.camera.dropout_probability) + "\n";
  y += "  outlier_probability: " + num(s.camera.outlier_probability) + "\n";
  y += "  outlier_std_m: " + num(s.camera.outlier_std_m) + "\n";
  y += "  first_exposure_s: " + num(s.camera.first_exposure_s) + "\n";
  y += "integrator:\n";
  y += "  relative_tolerance: " + num(s.integrator.relative_tolerance) + "\n";
  y += "  absolute_tolerance: " + num(s.integrator.absolute_tolerance) + "\n";
  y += "  absolute_tolerance_velocity: " + num(s.integrator.absolute_tolerance_velocity) + "\n";
  y += "  ball_relative_tolerance: " + num(s.integrator.ball_relative_tolerance) + "\n";
  y += "  max_steps_per_call: " + std::to_string(s.integrator.max_steps_per_call) + "\n";
  y += std::string("  analytic_jacobian: ") + (s.integrator.jacobian == JacobianKind::analytic ? "true" : "false") + "\n";
  y += "throws:\n";
  for (const auto& t : s.throws) {
    y += "  - release_time_s: " + num(t.release_time_s) + "\n";
    y += "    position_m: " + vec<3>(t.position_m) + "\n";
    y += "    velocity_mps: " + vec<3>(t.velocity_mps) + "\n";
    y += "    target_m: " + vec<3>(t.target_m) + "\n";
    y += "    flight_time_s: " + num(t.flight_time_s) + "\n";
  }
  return y;
}

std::string save_scenario(const std::string& path, const Scenario& s) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return tmp + ": cannot open for writing";
    out << scenario_to_yaml(s);
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      return tmp + ": write failed";
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return "cannot rename " + tmp + " to " + path;
  return {};
}

Scenario make_random_scenario(const ThrowDistribution& distribution, std::uint64_t seed, int count,
                              const BallConfig& ball) {
  Scenario s;
  s.name = "random throws, seed " + std::to_string(seed);
  s.seed = seed;
  s.ball = ball;
  SimRandom rng(seed);
  for (int i = 0; i < count; ++i) s.throws.push_back(sample_throw(distribution, ball, rng));
  return s;
}

}  // namespace retro::sim
