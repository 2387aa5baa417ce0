// Host side of the embedded test (tests/embedded/run_embedded_test.cmake drives it):
//   retro_embedded_host print <double|float>
//       runs the test program (image/program.hpp, the same source as the bare-metal image) and prints it
//   retro_embedded_host compare <image_output> <double|float> <reference: double|float> <tolerance> [only=P,..|skip=P,..]
//       runs the program here and compares it with the output the image printed under QEMU: keys and
//       integers exactly, values to |image - host| <= tolerance * max(1, |host|); prints a summary.
//       only= / skip=: compare only the keys starting with one of the comma-separated prefixes, or all
//       others (the line count and key order are still checked for every line)
//   retro_embedded_host stack <image_name> <files.ci...>
//       worst static stack depth: longest path, weighted by the frame sizes GCC wrote with
//       -fcallgraph-info=su, through the merged call graph of the image's translation units
// Exit status 0 on success, 1 on a mismatch or bad input (with a message naming the file and line).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "program.hpp"

namespace {

std::vector<std::string>* g_lines = nullptr;
void collect_line(const char* line) { g_lines->emplace_back(line); }

std::vector<std::string> run_host(const std::string& scalar) {
  std::vector<std::string> lines;
  g_lines = &lines;
  retro::embedded::Report report(&collect_line);
  // Static, as in the image (and too large for comfort on a thread's stack).
  static retro::embedded::ProgramState<float> float_state;
  static retro::embedded::ProgramState<double> double_state;
  if (scalar == "float") {
    (void)retro::embedded::run_program<float>(report, float_state);
  } else {
    (void)retro::embedded::run_program<double>(report, double_state);
  }
  g_lines = nullptr;
  return lines;
}

struct Entry {
  std::string key;
  char type = '?';  // d, f, i
  double value = 0.0;
  long integer = 0;
  std::uint64_t bits = 0;
};

bool parse_line(const std::string& raw, Entry& e) {
  std::string line = raw;
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
  std::istringstream in(line);
  std::string type, payload;
  if (!(in >> e.key >> type >> payload) || type.size() != 1) return false;
  e.type = type[0];
  char* end = nullptr;
  if (e.type == 'd' && payload.size() == 16) {
    e.bits = std::strtoull(payload.c_str(), &end, 16);
    e.value = std::bit_cast<double>(e.bits);
  } else if (e.type == 'f' && payload.size() == 8) {
    e.bits = std::strtoull(payload.c_str(), &end, 16);
    e.value = static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(e.bits)));
  } else if (e.type == 'i') {
    e.integer = std::strtol(payload.c_str(), &end, 10);
  } else {
    return false;
  }
  return end != nullptr && *end == '\0';
}

bool is_data(const std::string& line) { return !line.empty() && line[0] != '#' && line[0] != '\n'; }

std::vector<std::string> split_prefixes(const std::string& list) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(list);
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

int compare(const std::string& path, const std::string& image_scalar, const std::string& reference_scalar,
            double tolerance, const std::string& filter) {
  // filter: "" (all keys), "only=<prefixes>" or "skip=<prefixes>"
  const bool only = filter.rfind("only=", 0) == 0;
  const bool skip = filter.rfind("skip=", 0) == 0;
  const std::vector<std::string> prefixes = split_prefixes(only || skip ? filter.substr(5) : std::string());
  auto selected = [&](const std::string& key) {
    if (!only && !skip) return true;
    bool match = false;
    for (const std::string& p : prefixes) match = match || key.rfind(p, 0) == 0;
    return only ? match : !match;
  };
  std::ifstream file(path);
  if (!file) {
    std::cerr << "compare: cannot read image output '" << path << "'\n";
    return 1;
  }
  std::vector<std::pair<int, Entry>> image;
  std::string line;
  for (int number = 1; std::getline(file, line); ++number) {
    if (!is_data(line)) continue;
    Entry e;
    if (!parse_line(line, e)) {
      std::cerr << path << ":" << number << ": malformed line '" << line << "'\n";
      return 1;
    }
    image.emplace_back(number, e);
  }
  std::vector<Entry> host;
  for (const std::string& l : run_host(reference_scalar)) {
    if (!is_data(l)) continue;
    Entry e;
    if (!parse_line(l, e)) {
      std::cerr << "host program printed a malformed line '" << l << "'\n";
      return 1;
    }
    host.push_back(e);
  }
  if (image.size() != host.size()) {
    std::cerr << path << ": " << image.size() << " values, the host printed " << host.size()
              << " (the image stopped early or the sources differ)\n";
    return 1;
  }
  const char expected_type = image_scalar == "float" ? 'f' : 'd';
  std::size_t failures = 0, identical = 0, values = 0;
  double worst = 0.0;
  std::string worst_key = "-";
  for (std::size_t n = 0; n < host.size(); ++n) {
    const auto& [number, a] = image[n];
    const Entry& b = host[n];
    if (a.key != b.key) {
      std::cerr << path << ":" << number << ": key '" << a.key << "', host has '" << b.key << "'\n";
      return 1;
    }
    if (!selected(a.key)) continue;
    if (b.type == 'i' || a.type == 'i') {
      if (a.type != b.type || a.integer != b.integer) {
        // Statuses must agree always; counts (iterations) only at equal precision.
        const bool must_match = image_scalar == reference_scalar || a.key.find("status") != std::string::npos ||
                                a.key.find("state") != std::string::npos || a.key.rfind("end.", 0) == 0;
        std::cerr << path << ":" << number << ": " << a.key << " = " << a.integer << ", host " << b.integer
                  << (must_match ? "" : " (a count: information only at different precision)") << "\n";
        if (must_match) ++failures;
      }
      continue;
    }
    if (a.type != expected_type) {
      std::cerr << path << ":" << number << ": " << a.key << " has type '" << a.type << "', expected '"
                << expected_type << "'\n";
      return 1;
    }
    ++values;
    if (a.type == b.type && a.bits == b.bits) ++identical;
    const double scaled = std::fabs(a.value - b.value) / std::max(1.0, std::fabs(b.value));
    if (!(scaled <= tolerance)) {  // also catches NaN
      std::fprintf(stderr, "%s:%d: %s image %.17g host %.17g (scaled difference %.3g > %.3g)\n", path.c_str(),
                   number, a.key.c_str(), a.value, b.value, scaled, tolerance);
      ++failures;
    }
    if (scaled > worst || std::isnan(scaled)) {
      worst = scaled;
      worst_key = a.key;
    }
  }
  std::printf("%s%s image (%s) vs host (%s): %zu values, %zu bit-identical, max |a-b|/max(1,|b|) = %.3g at %s"
              " (tolerance %.3g): %s\n",
              filter.empty() ? "" : ("[" + filter + "] ").c_str(), image_scalar.c_str(), path.c_str(), reference_scalar.c_str(), values, identical, worst,
              worst_key.c_str(), tolerance, failures == 0 ? "PASS" : "FAIL");
  return failures == 0 ? 0 : 1;
}

// ---- worst static stack depth from GCC's -fcallgraph-info=su (VCG) files ----
struct Node {
  std::string label;
  long bytes = -1;  // -1: no frame size known (a library function compiled without -fstack-usage)
  bool dynamic = false;
  std::set<std::string> callees;
};

std::string field(const std::string& line, const std::string& name) {
  const std::string key = name + ": \"";
  const auto at = line.find(key);
  if (at == std::string::npos) return {};
  std::string out;
  for (std::size_t i = at + key.size(); i < line.size() && line[i] != '"'; ++i) {
    if (line[i] == '\\' && i + 1 < line.size()) {
      out += line[i + 1] == 'n' ? '\n' : line[i + 1];
      ++i;
    } else {
      out += line[i];
    }
  }
  return out;
}

// Local (inline/template) functions are titled "<file>:<mangled>"; merge them by the mangled name.
std::string symbol_of(const std::string& title) {
  const auto colon = title.rfind(':');
  return colon == std::string::npos ? title : title.substr(colon + 1);
}

int stack_report(const std::string& image, const std::vector<std::string>& files) {
  std::map<std::string, Node> graph;
  for (const std::string& path : files) {
    std::ifstream in(path);
    if (!in) {
      std::cerr << "stack: cannot read '" << path << "'\n";
      return 1;
    }
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("node:", 0) == 0) {
        Node& n = graph[symbol_of(field(line, "title"))];
        const std::string label = field(line, "label");
        const auto bytes_at = label.rfind('\n');
        if (bytes_at != std::string::npos && label.find(" bytes (", bytes_at) != std::string::npos) {
          n.bytes = std::strtol(label.c_str() + bytes_at + 1, nullptr, 10);
          n.dynamic = label.find("dynamic", bytes_at) != std::string::npos;
        }
        if (n.label.empty() || n.bytes >= 0) n.label = label.substr(0, label.find('\n'));
      } else if (line.rfind("edge:", 0) == 0) {
        graph[symbol_of(field(line, "sourcename"))].callees.insert(symbol_of(field(line, "targetname")));
      }
    }
  }
  // Longest path by depth-first search with memoisation; a cycle (recursion) is an error.
  std::map<std::string, long> depth;
  std::map<std::string, std::string> next;
  std::set<std::string> on_path, unknown;
  bool cycle = false;
  auto visit = [&](auto&& self, const std::string& f) -> long {
    if (auto it = depth.find(f); it != depth.end()) return it->second;
    if (on_path.count(f) != 0) {
      std::cerr << "stack: recursion through " << f << "\n";
      cycle = true;
      return 0;
    }
    on_path.insert(f);
    const Node& n = graph[f];
    if (n.bytes < 0 && f != "__indirect_call") unknown.insert(f);
    long best = 0;
    for (const std::string& c : n.callees) {
      const long d = self(self, c);
      if (d > best || next.count(f) == 0) next[f] = c;
      best = std::max(best, d);
    }
    on_path.erase(f);
    return depth[f] = std::max(0L, n.bytes) + best;
  };
  // Reset_Handler is naked assembly that branches to retro_start (no call edge in the graph).
  const long worst = visit(visit, "retro_start");
  for (const auto& [name, n] : graph) {
    if (n.dynamic) std::cout << "stack: " << image << ": dynamic frame in " << n.label << "\n";
  }
  std::cout << "stack: " << image << ": worst static stack depth from reset (retro_start) = " << worst << " bytes; path:\n";
  for (std::string f = "retro_start"; !f.empty();) {
    const Node& n = graph[f];
    std::cout << "  " << (n.bytes < 0 ? std::string("?") : std::to_string(n.bytes)) << "\t"
              << (n.label.empty() ? f : n.label) << "\n";
    auto it = next.find(f);
    f = it == next.end() ? std::string() : it->second;
  }
  std::cout << "stack: " << image << ": functions without a frame size (newlib/libgcc, counted as 0):";
  for (const std::string& u : unknown) std::cout << " " << u;
  std::cout << "\nstack: " << image << ": indirect calls are the report sink (semihosting_write, 0 bytes) and "
            << "static constructors\n";
  return cycle ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() == 2 && args[0] == "print" && (args[1] == "double" || args[1] == "float")) {
    for (const std::string& l : run_host(args[1])) std::cout << l;
    return 0;
  }
  if ((args.size() == 5 || args.size() == 6) && args[0] == "compare") {
    char* end = nullptr;
    const double tolerance = std::strtod(args[4].c_str(), &end);
    if (end == nullptr || *end != '\0' || !(tolerance >= 0.0)) {
      std::cerr << "compare: tolerance '" << args[4] << "' is not a non-negative number\n";
      return 1;
    }
    const std::string filter = args.size() == 6 ? args[5] : std::string();
    if (!filter.empty() && filter.rfind("only=", 0) != 0 && filter.rfind("skip=", 0) != 0) {
      std::cerr << "compare: filter '" << filter << "' is not only=<prefixes> or skip=<prefixes>\n";
      return 1;
    }
    return compare(args[1], args[2], args[3], tolerance, filter);
  }
  if (args.size() >= 3 && args[0] == "stack") {
    return stack_report(args[1], std::vector<std::string>(args.begin() + 2, args.end()));
  }
  std::cerr << "usage: retro_embedded_host print <double|float>\n"
               "       retro_embedded_host compare <image_output> <double|float> <double|float> <tolerance> [only=P,..|skip=P,..]\n"
               "       retro_embedded_host stack <image> <file.ci>...\n";
  return 1;
}
