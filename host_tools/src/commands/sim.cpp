// `retro sim`: simulated catches on the CVODE plant with the catching controller.
//
//   retro sim                                   the built-in default throw and config (the README's main job)
//   retro sim --method oracle --config my.yaml  another method / config (defaults: host_tools/configs/default.yaml)
//   retro sim --scenario throws.yaml --json     every throw of a scenario file, one JSON line each
//   retro sim --random 20 --seed 3              20 randomized reachable throws (the plant's distribution)
//   retro sim --plot out/catch.png --trace out/catch.csv
//   retro sim --view out/catch.html             the traced throw as a 3D replay page (docs/viewer.md)
//   retro sim --over-can                        the same catch through the CANopen master, an in-memory CAN bus
//                                               and seven simulated CiA 402 drives on the plant (CSP or CST from
//                                               controller.command_interface; docs/hal.md)
//   retro sim --can-interface vcan0             the same over a kernel CAN interface (two SocketCAN sockets)
//   retro sim --over-can --can-fd               the CAN FD PDO layout (one TPDO per axis)
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "retro_tools/catch_jobs.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/throw_summary_json.hpp"
#include "retro_tools/trace_plot.hpp"
#include "retro_tools/view_page.hpp"
#include "retro_tools/command.hpp"
#include "retro_tools/progress.hpp"

namespace {

using retro::tools::ThrowSummary;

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

// One throw: the block a newcomer reads first (the README's main job), one fact a line.
void print_single(const ThrowSummary& s) {
  std::printf("throw '%s', method %s: %s\n", s.scenario.c_str(), s.method.c_str(), s.caught ? "CAUGHT" : "missed");
  std::printf("  miss distance   %.1f mm (hand-ball relative speed %.2f m/s)\n", s.miss_distance_m * 1e3,
              s.relative_speed_mps);
  std::printf("  intercept time  %.3f s (simulated time; the controller's final intercept)\n", s.intercept_time_s);
  std::printf("  adjustments     %u RETRO adjustments, %u re-plans\n", s.adjustments, s.replans);
  std::printf("  compute         median tick %.1f us, worst tick %.1f us, %.2f ms in all\n", s.tick_us_median,
              s.tick_us_max, s.compute_ms_total);
  if (s.regret) std::printf("  regret          %.4g (control-cost difference %.4g)\n", *s.regret, *s.control_cost_difference);
  std::printf("  run ended       %s\n", s.status.c_str());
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
  std::string config_path, scenario_path, trace_path, plot_path, view_path, method_name, can_interface;
  bool json = false, regret = false, over_can = false, can_fd = false, progress = false;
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
  app.add_option("--view", view_path, "write a 3D replay page (HTML) of the traced throw (as retro view)");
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
  app.add_flag("--progress", progress,
               "with several throws (--random, --scenario): progress line on stderr (done/total, rate, time left) "
               "even when stderr is not a terminal");
  CLI11_PARSE(app, argc, argv);
  seed_given = seed_opt->count() > 0;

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

  std::vector<retro::tools::CatchJob> jobs;
  {
    const std::string err = retro::tools::catch_jobs(scenario_path, random_throws,
                                                     seed_given ? std::optional<std::uint64_t>(seed) : std::nullopt, cfg, jobs);
    if (!err.empty()) {
      std::fprintf(stderr, "retro sim: %s\n", err.c_str());
      return 1;
    }
  }

  if ((!trace_path.empty() || !plot_path.empty() || !view_path.empty()) && trace_throw >= jobs.size()) {
    std::fprintf(stderr, "retro sim: --trace-throw %zu: there are only %zu throws\n", trace_throw, jobs.size());
    return 2;
  }
  int caught = 0;
  int failures = 0;
  retro::tools::ProgressLine line("retro sim", "throws", jobs.size(), progress && jobs.size() > 1);
  const bool show_progress = jobs.size() > 1;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (show_progress) line.update(i);
    std::vector<retro::tools::TraceRow> trace;
    const bool want_trace = i == trace_throw && (!trace_path.empty() || !plot_path.empty() || !view_path.empty());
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
    if (show_progress) line.clear();
    if (json) {
      std::printf("%s\n", retro::tools::throw_summary_json(s).dump().c_str());
    } else if (jobs.size() == 1 && !s.can) {
      print_single(s);
    } else {
      print_human(s);
    }
    std::fflush(stdout);
    if (want_trace) {
      // with the meta lines that `retro replay` needs (the throw, seed, method, scenario, config text)
      const retro::tools::TraceMeta meta = retro::tools::make_trace_meta(
          cfg, jobs[i].ball_throw, jobs[i].seed, method, jobs[i].name, read_text(config_path));
      if (!trace_path.empty()) {
        const std::string err = retro::tools::write_trace_csv(trace_path, trace, &meta);
        if (!err.empty()) {
          std::fprintf(stderr, "retro sim: --trace: %s\n", err.c_str());
          return 1;
        }
        if (!json) std::printf("  trace           %s (retro plot and retro replay read it)\n", trace_path.c_str());
      }
      if (!plot_path.empty()) {
        const std::string err = retro::tools::write_trace_plot(plot_path, trace, s);
        if (!err.empty()) {
          std::fprintf(stderr, "retro sim: --plot: %s\n", err.c_str());
          return 1;
        }
        if (!json) std::printf("  plot            %s\n", plot_path.c_str());
      }
      if (!view_path.empty()) {
        const std::string err = retro::tools::write_view_page(view_path, trace, meta, {});
        if (!err.empty()) {
          std::fprintf(stderr, "retro sim: --view: %s\n", err.c_str());
          return 1;
        }
        if (!json) std::printf("  3D replay       %s (open it in a browser)\n", view_path.c_str());
      }
    }
  }
  if (show_progress) line.finish(jobs.size());
  if (!json && jobs.size() > 1)
    std::printf("caught %d of %zu throws (%.1f%%)\n", caught, jobs.size(), 100.0 * caught / jobs.size());
  return failures > 0 ? 2 : 0;
}

}  // namespace

RETRO_TOOL_COMMAND(sim, "Simulate catches on the plant (method, config, scenario, trace, plot, JSON)", run_sim)
