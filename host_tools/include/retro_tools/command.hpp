#pragma once
// Subcommand registry of the `retro` tool. A subcommand is one .cpp file in host_tools/src/commands/:
//
//   namespace { int run(int argc, char** argv) { ... return 0; } }
//   RETRO_TOOL_COMMAND(model, "Print the arm model at a configuration as JSON", run)
//
// `argv[0]` is the subcommand name; parse the rest with CLI11. Return the process exit status: 0 on
// success, 1 for bad input (after printing a message that names the argument, file, line or field), 2 for
// a failure of the run itself. Never call exit(): main() returns what the command returns.
#include <cstddef>

namespace retro::tools {

using CommandFn = int (*)(int argc, char** argv);

struct Command {
  const char* name;
  const char* summary;
  CommandFn run;
};

// Registration happens in static initialisers; the registry is a fixed array so that order of
// initialisation cannot bite.
bool register_command(const Command& command) noexcept;
const Command* find_command(const char* name) noexcept;
std::size_t command_count() noexcept;
const Command& command_at(std::size_t i) noexcept;

}  // namespace retro::tools

#define RETRO_TOOL_CONCAT_INNER(a, b) a##b
#define RETRO_TOOL_CONCAT(a, b) RETRO_TOOL_CONCAT_INNER(a, b)
#define RETRO_TOOL_COMMAND(name, summary, fn)                                   \
  namespace {                                                                   \
  [[maybe_unused]] const bool RETRO_TOOL_CONCAT(retro_tool_registered_, name) = \
      ::retro::tools::register_command({#name, summary, fn});                   \
  }
