// `retro version`: what this binary is and how it was built (for bug reports and sweep provenance).
#include <cstdio>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "retro_tools/command.hpp"

namespace {
int run_version(int argc, char** argv) {
  CLI::App app{"Print the retro version, compiler and Eigen version", "retro version"};
  CLI11_PARSE(app, argc, argv);
  std::printf("retro %s\ncompiler %s\neigen %d.%d.%d\nsimd %s\n", RETRO_VERSION_STRING, __VERSION__,
              EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, Eigen::SimdInstructionSetsInUse());
  return 0;
}
}  // namespace
RETRO_TOOL_COMMAND(version, "Print version and build information", run_version)
