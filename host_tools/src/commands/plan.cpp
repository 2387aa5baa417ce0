// `retro plan`: one DDP solve from the home pose (or --from) to a target, printed as one JSON object.
//
//   retro plan --form paper|torque --target x,y,z --horizon-s S [--from q1,..,q7] [--warm-from x,y,z]
//              [--steps 25|50|100|200]
// dt = horizon / steps. --warm-from first solves for that target, then re-solves for --target from
// the previous plan (the receding-horizon warm start); `iterations` and `solve_us` are the second solve's.
// The solve and the JSON keys: retro_tools/plan_solve.hpp.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "retro_tools/command.hpp"
#include "retro_tools/plan_solve.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Plan one DDP trajectory to a target and print it as JSON", "retro plan"};
  retro::tools::PlanRequest a;
  app.add_option("--form", a.form, "paper (joint-velocity controls) or torque")->required();
  app.add_option("--target", a.target, "target TCP position x,y,z (m, base frame)")->required()->delimiter(',');
  app.add_option("--horizon-s", a.horizon_s, "horizon (s); dt = horizon / steps")->required();
  app.add_option("--from", a.from, "start configuration q1,..,q7 (rad; default: home)")->delimiter(',');
  app.add_option("--warm-from", a.warm_from, "solve for this target first, then warm-start")->delimiter(',');
  app.add_option("--steps", a.steps, "horizon steps T: 25, 50, 100 or 200 (default 50)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 1;
  }
  nlohmann::json out;
  std::string error;
  const int code = retro::tools::solve_plan(a, out, error);
  if (code == 1) {
    std::fprintf(stderr, "retro plan: %s\n", error.c_str());
    return 1;
  }
  std::printf("%s\n", out.dump().c_str());
  return code;
}
}  // namespace

RETRO_TOOL_COMMAND(plan, "Plan one DDP trajectory (paper or torque form) and print it as JSON", run)
