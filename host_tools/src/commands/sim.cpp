// `retro sim`: simulated catches on the CVODE plant with the catching controller.
//
//   retro sim                                   the built-in default throw and config (the README's main job)
//   retro sim --method oracle --config my.yaml  another method / config (defaults: host_tools/configs/default.yaml)
//   retro sim --scenario throws.yaml --json     every throw of a scenario file, one JSON line each
//   retro sim --random 20 --seed 3              20 randomized reachable throws (the plant's distribution)
//   retro sim --plot out/catch.png --trace out/catch.csv
//   retro sim --over-can                        the same catch through the CANopen master, an in-memory CAN bus
//                                               and seven simulated CiA 402 drives on the plant (CSP or CST from
//                                               controller.command_interface; docs/hal.md)
//   retro sim --can-interface vcan0             the same over a kernel CAN interface (two SocketCAN sockets)
//   retro sim --over-can --can-fd               the CAN FD PDO layout (one TPDO per axis)
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "retro/sim/scenario.hpp"
#include "retro/sim/sim_random.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/command.hpp"

namespace {

using retro::tools::ThrowSummary;

nlohmann::json to_json(const ThrowSummary& s) {
  nlohmann::json j;
  j["scenario"] = s.scenario;
  j["method"] = s.method;
  j["caught"] = s.caught;
  j["miss_distance_m"] = s.miss_distance_m;
  j["intercept_time_s"] = s.intercept_time_s;
  j["adjustments"] = s.adjustments;
  j["replans"] = s.replans;
  j["tick_us_median"] = s.tick_us_median;
  j["tick_us_max"] = s.tick_us_max;
  j["compute_ms_total"] = s.compute_ms_total;
  j["regret"] = s.regret ? nlohmann::json(*s.regret) : nlohmann::json(nullptr);
  j["control_cost_difference"] =
      s.control_cost_difference ? nlohmann::json(*s.control_cost_difference) : nlohmann::json(nullptr);
  j["cost"] = s.cost;
  j["control_cost"] = s.control_cost;
  j["relative_speed_mps"] = s.relative_speed_mps;
  j["controller_state"] = s.controller_state;
  j["status"] = s.status;
  j["peak_tcp_speed_mps"] = s.peak_tcp_speed_mps;
  j["peak_elbow_speed_mps"] = s.peak_elbow_speed_mps;
  j["peak_joint_velocity_fraction"] = s.peak_joint_velocity_fraction;
  j["peak_joint_torque_fraction"] = s.peak_joint_torque_fraction;
  j["peak_tracking_error_rad"] = s.peak_tracking_error_rad;
  j["peak_external_torque_nm"] = s.peak_external_torque_nm;
  if (s.can) {
    const auto& c = *s.can;
    j["can"] = {{"mode", c.mode},
                {"transport", c.transport},
                {"fd", c.fd},
                {"operation_enabled", c.operation_enabled},
                {"enabled_at_s", c.enabled_at_s},
                {"cycles", c.cycles},
                {"frames", c.frames},
                {"payload_bytes", c.payload_bytes},
                {"dropped", c.dropped},
                {"timeouts", c.timeouts},
                {"frames_per_cycle", c.frames_per_cycle},
                {"bus_load", c.bus_load},
                {"bus_load_worst", c.bus_load_worst},
                {"trips", c.trips},
                {"trip_reason", c.trip_reason},
                {"limited_commands", c.limited_commands},
                {"rejected_commands", c.rejected_commands},
                {"missed_syncs", c.missed_syncs},
                {"malformed_frames", c.malformed_frames}};
  }
  return j;
}

void print_human(const ThrowSummary& s) {
  std::printf("%-24s %-18s %-10s miss %6.1f mm  rel. speed %4.2f m/s  intercept %.3f s  adjustments %u  replans %u\n",
              s.scenario.c_str(), s.method.c_str(), s.caught ? "CAUGHT" : "missed", s.miss_distance_m * 1e3,
              s.relative_speed_mps, s.intercept_time_s, s.adjustments, s.replans);
  std::printf("%-24s tick compute: median %.1f us, worst %.1f us; total %.2f ms; status %s", "", s.tick_us_median,
              s.tick_us_max, s.compute_ms_total, s.status.c_str());
  if (s.regret) std::printf("; regret %.4g, control-cost difference %.4g", *s.regret, *s.control_cost_difference);
  std::printf("\n");
  std::printf("%-24s executed peaks: TCP %.2f m/s, elbow %.2f m/s, joint velocity %.2f and torque %.2f of the limits "
              "(%s the Panda's limits)\n",
              "", s.peak_tcp_speed_mps, s.peak_elbow_speed_mps, s.peak_joint_velocity_fraction,
              s.peak_joint_torque_fraction, within_panda_limits(s) ? "within" : "OUTSIDE");
  if (s.can) {
    const auto& c = *s.can;
    std::printf("%-24s CAN %s%s over %s: drives %s at %.3f s; %llu frames in %llu cycles (%.1f per cycle enabled), bus "
                "load %.1f %% of %s (%.1f %% worst-case stuffing); trips %llu (%s), limited %llu, dropped %llu, "
                "timeouts %llu\n",
                "", c.mode.c_str(), c.fd ? " (FD layout)" : "", c.transport.c_str(), c.operation_enabled ? "operation enabled" : "NOT operation enabled",
                c.enabled_at_s, static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.cycles),
                c.frames_per_cycle, 100.0 * c.bus_load, c.fd ? "1 Mbit/s, FD data 5 Mbit/s" : "1 Mbit/s",
                100.0 * c.bus_load_worst,
                static_cast<unsigned long long>(c.trips), c.trip_reason.c_str(),
                static_cast<unsigned long long>(c.limited_commands), static_cast<unsigned long long>(c.dropped),
                static_cast<unsigned long long>(c.timeouts));
  }
}

// The text of the --config file (empty without one); it was loaded successfully before.
std::string read_text(const std::string& path) {
  if (path.empty()) return "";
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int run_sim(int argc, char** argv) {
  CLI::App app{"Simulate catches on the CVODE plant with the catching controller", "retro sim"};
  std::string config_path, scenario_path, trace_path, plot_path, method_name, can_interface;
  bool json = false, regret = false, over_can = false, can_fd = false;
  int random_throws = 0;
  std::uint64_t seed = 0;
  bool seed_given = false;
  app.add_option("--config", config_path, "YAML config (defaults: host_tools/configs/default.yaml, built in)")
      ->check(CLI::ExistingFile);
  app.add_option("--method", method_name,
                 "oracle | multi_run_ddp | warm_start_mpc | retro_paper | retro_sensitivity (default: the config's)");
  app.add_option("--scenario", scenario_path, "scenario file with one or more throws (docs/scenarios.md)")
      ->check(CLI::ExistingFile);
  app.add_option("--random", random_throws, "simulate N randomized reachable throws (the plant's distribution)")
      ->check(CLI::Range(1, 100000));
  auto* seed_opt = app.add_option("--seed", seed, "run seed (default: the config's / the scenario's)");
  app.add_option("--trace", trace_path, "write a per-tick CSV trace of one throw (the first, or --trace-throw)");
  app.add_option("--plot", plot_path, "write a PNG plot of the traced throw (gnuplot)");
  std::size_t trace_throw = 0;
  app.add_option("--trace-throw", trace_throw, "which throw --trace and --plot record (0-based index, default 0)");
  app.add_flag("--json", json, "print one JSON summary line per throw");
  app.add_flag("--regret", regret, "also run the oracle on each throw and report regret");
  app.add_flag("--over-can", over_can,
               "run the arm through the CANopen master, an in-memory CAN bus and seven simulated CiA 402 drives on "
               "the plant (CSP or CST from controller.command_interface) and print the CAN statistics");
  app.add_option("--can-interface", can_interface,
                 "as --over-can, but over this SocketCAN interface (e.g. vcan0: two sockets, the kernel's CAN stack "
                 "in between); the interface must carry no other traffic (with --can-fd: MTU 72)");
  app.add_flag("--can-fd", can_fd,
               "with --over-can or --can-interface: the CAN FD PDO layout (one 16-byte TPDO per axis, BRS)");
  CLI11_PARSE(app, argc, argv);
  seed_given = seed_opt->count() > 0;
  if (!scenario_path.empty() && random_throws > 0) {
    std::fprintf(stderr, "retro sim: --scenario and --random exclude each other\n");
    return 1;
  }

  retro::tools::CatchConfig cfg = retro::tools::default_catch_config();
  if (!config_path.empty()) {
    const std::string err = retro::tools::load_catch_config(config_path, cfg);
    if (!err.empty()) {
      std::fprintf(stderr, "retro sim: %s\n", err.c_str());
      return 1;
    }
  }
  retro::control::Method method = cfg.controller.method;
  if (!method_name.empty()) {
    const auto m = retro::tools::parse_method(method_name);
    if (!m) {
      std::fprintf(stderr,
                   "retro sim: --method: unknown method '%s' (oracle, multi_run_ddp, warm_start_mpc, retro_paper, "
                   "retro_sensitivity)\n",
                   method_name.c_str());
      return 1;
    }
    method = *m;
  }

  struct Job {
    std::string name;
    retro::sim::BallThrow ball_throw;
    std::uint64_t seed;
  };
  std::vector<Job> jobs;
  if (!scenario_path.empty()) {
    retro::sim::Scenario sc;
    const std::string err = retro::sim::load_scenario(scenario_path, sc);
    if (!err.empty()) {
      std::fprintf(stderr, "retro sim: %s\n", err.c_str());
      return 1;
    }
    cfg.sim = sc.apply(cfg.sim);
    cfg.duration_s = sc.duration_s;
    if (seed_given) sc.seed = seed;
    for (std::size_t i = 0; i < sc.throws.size(); ++i)
      jobs.push_back({sc.throws.size() > 1 ? sc.name + "#" + std::to_string(i) : sc.name, sc.throws[i],
                      sc.run_seed(i)});
  } else if (random_throws > 0) {
    const std::uint64_t base = seed_given ? seed : cfg.seed;
    retro::sim::SimRandom rng(base);
    const retro::sim::ThrowDistribution dist;
    for (int i = 0; i < random_throws; ++i)
      jobs.push_back({"random#" + std::to_string(i), retro::sim::sample_throw(dist, cfg.sim.plant.ball, rng),
                      base + static_cast<std::uint64_t>(i)});
  } else {
    jobs.push_back({"default", cfg.default_throw, seed_given ? seed : cfg.seed});
  }

  if ((!trace_path.empty() || !plot_path.empty()) && trace_throw >= jobs.size()) {
    std::fprintf(stderr, "retro sim: --trace-throw %zu: there are only %zu throws\n", trace_throw, jobs.size());
    return 2;
  }
  int caught = 0;
  int failures = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    std::vector<retro::tools::TraceRow> trace;
    const bool want_trace = i == trace_throw && (!trace_path.empty() || !plot_path.empty());
    retro::tools::ArmRoute route(!can_interface.empty() ? retro::tools::ArmBackend::socketcan
                                 : over_can || can_fd   ? retro::tools::ArmBackend::can
                                                        : retro::tools::ArmBackend::direct);
    if (!can_interface.empty()) route.can_interface = can_interface;
    route.can_fd = can_fd;
    ThrowSummary s = retro::tools::run_catch(cfg, jobs[i].ball_throw, jobs[i].seed, method, jobs[i].name,
                                             want_trace ? &trace : nullptr, route);
    if (regret || method == retro::control::Method::oracle) {
      const ThrowSummary o = method == retro::control::Method::oracle
                                 ? s
                                 : retro::tools::run_catch(cfg, jobs[i].ball_throw, jobs[i].seed,
                                                           retro::control::Method::oracle, jobs[i].name, nullptr,
                                                           route);
      s.regret = s.cost - o.cost;
      s.control_cost_difference = s.control_cost - o.control_cost;
    }
    if (s.status.rfind("invalid_argument", 0) == 0) {
      std::fprintf(stderr, "retro sim: %s: %s\n", jobs[i].name.c_str(), s.status.c_str());
      return 1;
    }
    if (s.status.rfind("plant_failure", 0) == 0) ++failures;
    if (s.caught) ++caught;
    if (json) {
      std::printf("%s\n", to_json(s).dump().c_str());
    } else {
      print_human(s);
    }
    std::fflush(stdout);
    if (want_trace) {
      if (!trace_path.empty()) {
        // with the meta lines that `retro replay` needs (the throw, seed, method, scenario, config text)
        const retro::tools::TraceMeta meta = retro::tools::make_trace_meta(
            cfg, jobs[i].ball_throw, jobs[i].seed, method, jobs[i].name, read_text(config_path));
        const std::string err = retro::tools::write_trace_csv(trace_path, trace, &meta);
        if (!err.empty()) {
          std::fprintf(stderr, "retro sim: --trace: %s\n", err.c_str());
          return 1;
        }
      }
      if (!plot_path.empty()) {
        const std::string err = retro::tools::write_trace_plot(plot_path, trace, s);
        if (!err.empty()) {
          std::fprintf(stderr, "retro sim: --plot: %s\n", err.c_str());
          return 1;
        }
      }
    }
  }
  if (!json && jobs.size() > 1)
    std::printf("caught %d of %zu throws (%.1f%%)\n", caught, jobs.size(), 100.0 * caught / jobs.size());
  return failures > 0 ? 2 : 0;
}

}  // namespace

RETRO_TOOL_COMMAND(sim, "Simulate catches on the plant (method, config, scenario, trace, plot, JSON)", run_sim)
