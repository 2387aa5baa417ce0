// The 3D replay page (see retro_tools/view_page.hpp).
#include "retro_tools/view_page.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "retro/control/controller_types.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"
#include "retro/sim/plant.hpp"
#include "retro/sim/plant_config.hpp"
#include "viewer_script.hpp"  // kViewerScript: host_tools/viewer/replay.js (generated at configure time)

#ifndef RETRO_THREE_JS_DIR
#define RETRO_THREE_JS_DIR "/usr/share/javascript/three"
#endif

namespace retro::tools {
namespace {

// 0.1 mm: finer than anything a screen shows, and short numbers keep the page small.
double r4(double x) { return std::isfinite(x) ? std::round(x * 1e4) / 1e4 : 0.0; }

void push3(nlohmann::json& a, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) a.push_back(r4(v(i)));
}

bool read_file(const std::string& path, std::string& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::stringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return static_cast<bool>(f) || f.eof();
}

// Inline text must not end its <script> element early.
std::string script_safe(std::string s) {
  for (std::size_t i = 0; (i = s.find("</", i)) != std::string::npos; i += 3) s.replace(i, 2, "<\\/");
  return s;
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

// The 2-sigma ellipsoid of a covariance: three axis vectors (eigenvectors scaled by 2 sqrt(eigenvalue)).
// Negative eigenvalues (rounding of a near-singular matrix) count as zero.
void ellipsoid_axes(const Eigen::Matrix3d& cov, nlohmann::json& out) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (cov + cov.transpose()));
  for (int k = 0; k < 3; ++k) {
    const double lambda = es.info() == Eigen::Success ? std::max(0.0, es.eigenvalues()(k)) : 0.0;
    push3(out, es.eigenvectors().col(k) * (2.0 * std::sqrt(lambda)));
  }
}

nlohmann::json page_data(const std::vector<TraceRow>& rows, const TraceMeta& meta, int stride, const std::string& title) {
  const auto arm = model::make_panda<double>();
  auto data = std::make_unique<model::ArmData<double>>();
  nlohmann::json d;
  d["title"] = title;
  d["method"] = meta.method;
  d["scenario"] = meta.scenario.name;
  nlohmann::json names = nlohmann::json::array();
  for (int s = 0; s <= static_cast<int>(control::ControllerState::safe_stop); ++s)
    names.push_back(control::to_string(static_cast<control::ControllerState>(s)));
  d["state_names"] = names;
  nlohmann::json radii = nlohmann::json::array();
  for (const auto& sp : arm.link_spheres) radii.push_back(r4(sp.radius));
  d["sphere_radius"] = radii;
  d["ball_radius"] = meta.present ? meta.scenario.ball.radius_m : sim::BallConfig{}.radius_m;

  nlohmann::json t = nlohmann::json::array(), state = nlohmann::json::array(), frames = nlohmann::json::array(),
                 spheres = nlohmann::json::array(), ball = nlohmann::json::array(), phase = nlohmann::json::array(),
                 tcp = nlohmann::json::array(), intercept = nlohmann::json::array(), kl = nlohmann::json::array();
  std::array<Eigen::Vector3d, model::kLinkSpheres> centers{};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i % static_cast<std::size_t>(stride) != 0 && i + 1 != rows.size()) continue;
    const TraceRow& r = rows[i];
    t.push_back(r4(r.t_s));
    state.push_back(r.state);
    nlohmann::json f = nlohmann::json::array(), s = nlohmann::json::array();
    if (model::forward_kinematics(arm, *data, r.q) == model::ModelStatus::ok) {
      for (const auto& p : data->frame_position) push3(f, p);
      model::link_sphere_centers(arm, *data, centers);
      for (const auto& c : centers) push3(s, c);
    }
    frames.push_back(f);  // empty: a non-finite row (the page keeps the previous pose)
    spheres.push_back(s);
    nlohmann::json b = nlohmann::json::array(), h = nlohmann::json::array();
    push3(b, r.ball);
    push3(h, r.tcp);
    ball.push_back(b);
    tcp.push_back(h);
    phase.push_back(r.ball_phase);
    kl.push_back(std::isfinite(r.max_kl) ? r.max_kl : 0.0);
    if (r.has_intercept) {
      nlohmann::json ic = nlohmann::json::array();
      push3(ic, r.intercept);
      ic.push_back(r4(r.intercept_t_s));
      ellipsoid_axes(r.intercept_cov, ic);
      intercept.push_back(ic);
    } else {
      intercept.push_back(nullptr);
    }
  }
  d["t"] = t;
  d["state"] = state;
  d["frames"] = frames;
  d["spheres"] = spheres;
  d["ball"] = ball;
  d["ball_phase"] = phase;
  d["tcp"] = tcp;
  d["intercept"] = intercept;
  d["max_kl"] = kl;

  // the plan's predicted hand path each time the plan in force changed (all rows, not only the sampled)
  nlohmann::json plans = nlohmann::json::array();
  for (const TraceRow& r : rows) {
    if (r.plan_tcp.empty()) continue;
    nlohmann::json p = nlohmann::json::array();
    for (const auto& x : r.plan_tcp) push3(p, x);
    plans.push_back({{"t", r4(r.t_s)}, {"p", p}});
  }
  d["plans"] = plans;

  // events at tick resolution: controller state changes and ball phase changes
  nlohmann::json events = nlohmann::json::array();
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const TraceRow& a = rows[i - 1];
    const TraceRow& b = rows[i];
    if (a.state != b.state)
      events.push_back({{"t", r4(b.t_s)},
                        {"text", std::string(control::to_string(static_cast<control::ControllerState>(a.state))) +
                                     " -> " + control::to_string(static_cast<control::ControllerState>(b.state))}});
    if (a.ball_phase != b.ball_phase)
      events.push_back({{"t", r4(b.t_s)},
                        {"text", std::string("ball ") + sim::to_string(static_cast<sim::BallPhase>(b.ball_phase))}});
  }
  d["events"] = events;
  return d;
}

}  // namespace

std::string default_three_js_dir() {
  const char* env = std::getenv("RETRO_THREE_JS_DIR");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string(RETRO_THREE_JS_DIR);
}

std::string write_view_page(const std::string& path, const std::vector<TraceRow>& rows, const TraceMeta& meta,
                            const ViewOptions& options) {
  if (rows.empty()) return "the trace has no rows";
  if (options.stride_ticks < 1) return "stride: expected at least 1 tick, got " + std::to_string(options.stride_ticks);
  const std::string dir = options.three_js_dir.empty() ? default_three_js_dir() : options.three_js_dir;
  std::string three, orbit;
  const std::string three_path = dir + "/three.min.js";
  const std::string orbit_path = dir + "/examples/js/controls/OrbitControls.js";
  if (!read_file(three_path, three))
    return three_path + ": cannot read three.js (Debian package libjs-three: apt-get install libjs-three)";
  if (!read_file(orbit_path, orbit))
    return orbit_path + ": cannot read OrbitControls.js (Debian package libjs-three: apt-get install libjs-three)";
  std::string title = options.title;
  if (title.empty()) title = meta.present ? meta.scenario.name + ", " + meta.method : "retro catch replay";
  const std::string json = script_safe(page_data(rows, meta, options.stride_ticks, title).dump());

  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) return path + ": cannot write the page";
    f << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << html_escape(title)
      << "</title>\n<style>" << kViewerStyle << "</style>\n</head><body>\n" << kViewerBody
      << "<script type=\"application/json\" id=\"retro-data\">" << json << "</script>\n"
      << "<script>" << script_safe(three) << "\n</script>\n<script>" << script_safe(orbit) << "\n</script>\n<script>"
      << script_safe(kViewerScript) << "\n</script>\n</body></html>\n";
    if (!f) return path + ": write failed";
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return path + ": cannot rename " + tmp;
  return "";
}

}  // namespace retro::tools
