// `retro replay`: re-run a recorded trace's throw through the controller and report where the decisions
// differ from the record.
//
//   retro sim --trace out/catch.csv && retro replay out/catch.csv        exit 0: the same decisions
//   retro replay out/catch.csv --config other.yaml                       what another config changes
//
// The trace must carry the meta lines of `retro sim --trace` (the throw, run seed, method, scenario and
// config text; see TraceMeta in retro_tools/catch_sim.hpp). The simulated plant and camera are
// deterministic for a seed, so the replay sees the same observations as long as the arm moves the same;
// the first difference is where the code, the defaults or the given config changed a decision.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "retro_tools/catch_sim.hpp"
#include "retro_tools/command.hpp"

namespace {

using retro::tools::TraceRow;

std::string state_name(int s) {
  if (s < 0 || s > static_cast<int>(retro::control::ControllerState::safe_stop)) return "state " + std::to_string(s);
  return retro::control::to_string(static_cast<retro::control::ControllerState>(s));
}

struct Transition {
  std::size_t tick = 0;
  double t_s = 0;
  int from = -1;  // -1: the first row
  int to = 0;
};

std::vector<Transition> transitions(const std::vector<TraceRow>& rows) {
  std::vector<Transition> out;
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (i == 0 || rows[i].state != rows[i - 1].state)
      out.push_back({i, rows[i].t_s, i == 0 ? -1 : rows[i - 1].state, rows[i].state});
  return out;
}

nlohmann::json to_json(const Transition& t) {
  return {{"tick", t.tick}, {"t_s", t.t_s}, {"from", t.from < 0 ? "" : state_name(t.from)}, {"to", state_name(t.to)}};
}

std::string describe(const Transition& t) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "tick %zu (t = %.3f s) %s -> %s", t.tick, t.t_s,
                t.from < 0 ? "start" : state_name(t.from).c_str(), state_name(t.to).c_str());
  return buf;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int run_replay(int argc, char** argv) {
  CLI::App app{
      "Re-run a recorded trace's throw (retro sim --trace) through the controller and report where the\n"
      "decisions differ: state transitions at other ticks, the largest |q_cmd difference|. Exit status 0 when\n"
      "the replay is identical (same states at every tick, q_cmd within --tolerance of the record as stored\n"
      "with 9 significant digits), 3 when it differs, 1 for bad input, 2 when the run itself failed.",
      "retro replay"};
  std::string trace_path, config_path, method_name, out_path;
  double tolerance = 0.0;
  bool json = false;
  app.add_option("trace", trace_path, "trace CSV written by retro sim --trace")->required()->check(CLI::ExistingFile);
  app.add_option("--config", config_path, "replay with this YAML config instead of the recorded one")
      ->check(CLI::ExistingFile);
  app.add_option("--method", method_name, "replay with this method instead of the recorded one");
  app.add_option("--tolerance", tolerance, "rad: q_cmd differences up to this count as identical (default 0)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--trace-out", out_path, "write the replayed trace (same format, with the meta lines)");
  app.add_flag("--json", json, "print the report as one JSON object");
  CLI11_PARSE(app, argc, argv);

  std::vector<TraceRow> recorded;
  retro::tools::TraceMeta meta;
  std::string err = retro::tools::read_trace_csv(trace_path, recorded, meta);
  if (!err.empty()) {
    std::fprintf(stderr, "retro replay: %s\n", err.c_str());
    return 1;
  }
  if (!meta.present) {
    std::fprintf(stderr,
                 "retro replay: %s:2: meta: no '# retro-trace-meta/1' lines (the throw, seed and config are not "
                 "recorded); record the trace again with `retro sim --trace`\n",
                 trace_path.c_str());
    return 1;
  }
  const std::string config_text = config_path.empty() ? meta.config_text : read_text(config_path);
  const std::string config_source = config_path.empty() ? trace_path + " (recorded config)" : config_path;
  retro::tools::CatchConfig cfg;
  err = retro::tools::config_from_trace_meta(meta, config_text, config_source, cfg);
  if (!err.empty()) {
    std::fprintf(stderr, "retro replay: %s\n", err.c_str());
    return 1;
  }
  const std::string method_text = method_name.empty() ? meta.method : method_name;
  const auto method = retro::tools::parse_method(method_text);
  if (!method) {
    std::fprintf(stderr, "retro replay: --method: unknown method '%s'\n", method_text.c_str());
    return 1;
  }
  const retro::sim::BallThrow& ball_throw = meta.scenario.throws.front();
  std::vector<TraceRow> replayed;
  const retro::tools::ThrowSummary s = retro::tools::run_catch(cfg, ball_throw, meta.scenario.seed, *method,
                                                               meta.scenario.name, &replayed);
  if (s.status.rfind("invalid", 0) == 0) {
    std::fprintf(stderr, "retro replay: the run failed: %s\n", s.status.c_str());
    return 2;
  }
  if (!out_path.empty()) {
    const retro::tools::TraceMeta out_meta = retro::tools::make_trace_meta(
        cfg, ball_throw, meta.scenario.seed, *method, meta.scenario.name, config_text);
    err = retro::tools::write_trace_csv(out_path, replayed, &out_meta);
    if (!err.empty()) {
      std::fprintf(stderr, "retro replay: --trace-out: %s\n", err.c_str());
      return 1;
    }
  }

  // ---- compare ----
  const std::size_t n = std::min(recorded.size(), replayed.size());
  std::ptrdiff_t first_state_diff = -1;
  std::ptrdiff_t first_q_diff = -1;
  double max_dq = 0.0;
  std::size_t max_dq_tick = 0;
  int max_dq_joint = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (first_state_diff < 0 && recorded[i].state != replayed[i].state) first_state_diff = static_cast<std::ptrdiff_t>(i);
    for (int j = 0; j < 7; ++j) {
      const double d = std::abs(retro::tools::trace_csv_value(replayed[i].q_cmd(j)) - recorded[i].q_cmd(j));
      if (!(d <= max_dq) && std::isfinite(d)) {
        max_dq = d;
        max_dq_tick = i;
        max_dq_joint = j;
      }
      if (first_q_diff < 0 && !(d <= tolerance)) first_q_diff = static_cast<std::ptrdiff_t>(i);
    }
  }
  const auto tr_rec = transitions(recorded);
  const auto tr_rep = transitions(replayed);
  std::vector<std::pair<std::ptrdiff_t, std::ptrdiff_t>> differing;  // indices into tr_rec / tr_rep (-1: none)
  {
    const std::size_t m = std::max(tr_rec.size(), tr_rep.size());
    for (std::size_t k = 0; k < m; ++k) {
      const bool a = k < tr_rec.size(), b = k < tr_rep.size();
      if (a && b && tr_rec[k].tick == tr_rep[k].tick && tr_rec[k].to == tr_rep[k].to && tr_rec[k].from == tr_rep[k].from)
        continue;
      differing.emplace_back(a ? static_cast<std::ptrdiff_t>(k) : -1, b ? static_cast<std::ptrdiff_t>(k) : -1);
    }
  }
  const bool identical = recorded.size() == replayed.size() && first_state_diff < 0 && first_q_diff < 0 &&
                         differing.empty();

  if (json) {
    nlohmann::json j;
    j["trace"] = trace_path;
    j["scenario"] = meta.scenario.name;
    j["method"] = retro::control::to_string(*method);
    j["seed"] = meta.scenario.seed;
    j["identical"] = identical;
    j["recorded_ticks"] = recorded.size();
    j["replayed_ticks"] = replayed.size();
    j["first_state_difference_tick"] = first_state_diff < 0 ? nlohmann::json(nullptr) : nlohmann::json(first_state_diff);
    j["first_q_cmd_difference_tick"] = first_q_diff < 0 ? nlohmann::json(nullptr) : nlohmann::json(first_q_diff);
    j["max_q_cmd_difference_rad"] = max_dq;
    j["max_q_cmd_difference_tick"] = max_dq_tick;
    j["max_q_cmd_difference_joint"] = max_dq_joint + 1;
    nlohmann::json d = nlohmann::json::array();
    for (const auto& [a, b] : differing)
      d.push_back({{"recorded", a < 0 ? nlohmann::json(nullptr) : to_json(tr_rec[static_cast<std::size_t>(a)])},
                   {"replayed", b < 0 ? nlohmann::json(nullptr) : to_json(tr_rep[static_cast<std::size_t>(b)])}});
    j["differing_transitions"] = d;
    j["replay_caught"] = s.caught;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("replay of %s: %s, %s, seed %llu: %zu recorded ticks, %zu replayed\n", trace_path.c_str(),
                meta.scenario.name.c_str(), retro::control::to_string(*method),
                static_cast<unsigned long long>(meta.scenario.seed), recorded.size(), replayed.size());
    std::printf("state transitions: %zu recorded, %zu replayed, %zu differ\n", tr_rec.size(), tr_rep.size(),
                differing.size());
    std::size_t shown = 0;
    for (const auto& [a, b] : differing) {
      if (++shown > 10) {
        std::printf("  ... %zu more\n", differing.size() - 10);
        break;
      }
      std::printf("  recorded: %-52s replayed: %s\n",
                  a < 0 ? "(none)" : describe(tr_rec[static_cast<std::size_t>(a)]).c_str(),
                  b < 0 ? "(none)" : describe(tr_rep[static_cast<std::size_t>(b)]).c_str());
    }
    if (first_state_diff >= 0) {
      const auto i = static_cast<std::size_t>(first_state_diff);
      std::printf("first tick with another state: %zu (t = %.3f s): recorded %s, replayed %s\n", i, recorded[i].t_s,
                  state_name(recorded[i].state).c_str(), state_name(replayed[i].state).c_str());
    }
    std::printf("max |q_cmd difference|: %.3g rad (tick %zu, t = %.3f s, joint %d)", max_dq, max_dq_tick,
                n > 0 ? recorded[max_dq_tick].t_s : 0.0, max_dq_joint + 1);
    if (first_q_diff >= 0)
      std::printf("; first tick above the tolerance %.3g rad: %td (t = %.3f s)", tolerance, first_q_diff,
                  recorded[static_cast<std::size_t>(first_q_diff)].t_s);
    std::printf("\n%s\n", identical ? "identical: the replay makes the recorded decisions"
                                    : "DIFFERENT: the replay's decisions differ from the record");
  }
  return identical ? 0 : 3;
}

}  // namespace

RETRO_TOOL_COMMAND(replay, "Re-run a recorded trace and report where the decisions differ (exit 0: identical)",
                   run_replay)
