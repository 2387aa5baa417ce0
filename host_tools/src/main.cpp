// `retro`: one command, many subcommands. `retro --help` lists them; `retro <cmd> --help` explains one.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>

#include "retro_tools/command.hpp"

namespace retro::tools {
namespace {
constexpr std::size_t kMaxCommands = 32;
Command g_commands[kMaxCommands];
std::size_t g_count = 0;
}  // namespace

bool register_command(const Command& command) noexcept {
  if (g_count >= kMaxCommands) return false;
  g_commands[g_count++] = command;
  return true;
}
const Command* find_command(const char* name) noexcept {
  for (std::size_t i = 0; i < g_count; ++i)
    if (std::strcmp(g_commands[i].name, name) == 0) return &g_commands[i];
  return nullptr;
}
std::size_t command_count() noexcept { return g_count; }
const Command& command_at(std::size_t i) noexcept { return g_commands[i]; }
}  // namespace retro::tools

namespace {
void print_usage(std::FILE* out) {
  std::fprintf(out,
               "retro: reactive trajectory optimisation for catching a thrown ball\n\n"
               "usage: retro <command> [options]    (retro <command> --help for its options)\n\ncommands:\n");
  std::size_t order[32];
  const std::size_t n = retro::tools::command_count();
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order, order + n, [](std::size_t a, std::size_t b) {
    return std::strcmp(retro::tools::command_at(a).name, retro::tools::command_at(b).name) < 0;
  });
  for (std::size_t i = 0; i < n; ++i) {
    const auto& c = retro::tools::command_at(order[i]);
    std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
  }
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    print_usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 1 : 0;
  }
  const auto* command = retro::tools::find_command(argv[1]);
  if (command == nullptr) {
    std::fprintf(stderr, "retro: unknown command '%s'\n\n", argv[1]);
    print_usage(stderr);
    return 1;
  }
  try {
    return command->run(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "retro %s: %s\n", argv[1], e.what());
    return 2;
  }
}
