// `retro model --q q1,..,q7 [--qd ..] [--tau ..]`: the Panda model at one state as one JSON object, so
// that anyone can check it against another library. Units: rad, rad/s, N m; omitted vectors are zero.
// Keys (matrices row-major, arrays of rows): tcp_position (m, base), tcp_rotation, jacobian (6x7, linear
// rows first, base frame), mass_matrix, gravity (holding torque), coriolis (C(q,qd) qd), qdd (ABA for
// tau, no friction), friction (Gaz friction torque at qd). Bad input: exit 1 with a message naming the
// argument.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "retro/model/arm_model.hpp"
#include "retro_tools/arm_report.hpp"
#include "retro_tools/command.hpp"

namespace {

using retro::model::JointVec;
using retro::model::kJoints;

// Parses "a,b,c,d,e,f,g" into 7 finite numbers; on failure writes a message naming `name`.
bool parse_joint_vector(const std::string& text, const char* name, JointVec<double>& out, std::string& error) {
  int count = 0;
  std::size_t pos = 0;
  while (true) {
    const std::size_t comma = text.find(',', pos);
    const std::string token = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (count >= kJoints) {
      error = std::string(name) + ": expected " + std::to_string(kJoints) + " comma-separated numbers, got more";
      return false;
    }
    const char* begin = token.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    if (token.empty() || end == begin || *end != '\0') {
      error = std::string(name) + ": element " + std::to_string(count + 1) + " ('" + token + "') is not a number";
      return false;
    }
    if (!std::isfinite(v) || errno == ERANGE) {
      error = std::string(name) + ": element " + std::to_string(count + 1) + " ('" + token + "') is not finite";
      return false;
    }
    out(count++) = v;
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  if (count != kJoints) {
    error = std::string(name) + ": expected " + std::to_string(kJoints) + " comma-separated numbers, got " +
            std::to_string(count);
    return false;
  }
  return true;
}

template <typename M>
nlohmann::json rows(const M& m) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    a.push_back(row);
  }
  return a;
}

template <typename V>
nlohmann::json vec(const V& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

int run_model(int argc, char** argv) {
  CLI::App app{"Print the Panda model (pose, Jacobian, M, g, C qd, ABA qdd, friction) at one state as JSON",
               "retro model"};
  std::string q_text, qd_text, tau_text;
  app.add_option("--q", q_text, "joint positions q1,..,q7 (rad)")->required();
  app.add_option("--qd", qd_text, "joint velocities (rad/s), default 0");
  app.add_option("--tau", tau_text, "joint torques for forward dynamics (N m), default 0");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "retro model: %s\n", e.what());
    return 1;
  }
  JointVec<double> q = JointVec<double>::Zero(), qd = JointVec<double>::Zero(), tau = JointVec<double>::Zero();
  std::string error;
  if (!parse_joint_vector(q_text, "--q", q, error) || (!qd_text.empty() && !parse_joint_vector(qd_text, "--qd", qd, error)) ||
      (!tau_text.empty() && !parse_joint_vector(tau_text, "--tau", tau, error))) {
    std::fprintf(stderr, "retro model: %s\n", error.c_str());
    return 1;
  }
  retro::tools::ArmReport r;
  if (!retro::tools::arm_report(q, qd, tau, JointVec<double>::Zero(), r)) {
    std::fprintf(stderr, "retro model: the model rejected the input\n");
    return 2;
  }
  nlohmann::json out;
  out["tcp_position"] = vec(r.tcp_position);
  out["tcp_rotation"] = rows(r.tcp_rotation);
  out["jacobian"] = rows(r.jacobian);
  out["mass_matrix"] = rows(r.mass_matrix);
  out["gravity"] = vec(r.gravity);
  out["coriolis"] = vec(r.coriolis);
  out["qdd"] = vec(r.qdd);
  out["friction"] = vec(r.friction);
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(model, "Print the arm model at a configuration as JSON", run_model)
