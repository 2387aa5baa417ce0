#pragma once
// Runs the `retro` binary (RETRO_BIN) from the tests of tests/tools and collects its output.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace retro_tools_test {

struct ToolRun {
  int status = -1;
  std::string out;  // stdout (and stderr when merged)
};

// `retro <args>`; stderr goes with stdout unless split_stderr (then stderr is dropped).
inline ToolRun run_tool(const std::string& args, bool drop_stderr = false) {
  const std::string cmd = std::string(RETRO_BIN) + " " + args + (drop_stderr ? " 2>/dev/null" : " 2>&1");
  FILE* p = popen(cmd.c_str(), "r");
  ToolRun r;
  if (p == nullptr) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) r.out += buf;
  const int rc = pclose(p);
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return r;
}

// Starts `retro <args>` without waiting (stdout and stderr to `log`); the caller waits with waitpid.
inline pid_t spawn_tool(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
  }
  std::vector<char*> argv;
  std::string bin = RETRO_BIN;
  argv.push_back(bin.data());
  std::vector<std::string> copy = args;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(bin.c_str(), argv.data());
  ::_exit(127);
}

inline std::string tmp_path(const std::string& name) { return ::testing::TempDir() + "retro_tools_" + name; }

inline bool exists(const std::string& path) { return std::ifstream(path).good(); }

inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// The header and rows of a sweep table (its '#' parameters line aside).
inline std::vector<std::string> table_lines(const std::string& path) {
  std::vector<std::string> out;
  for (auto& l : lines_of(read_file(path)))
    if (l.empty() || l[0] != '#') out.push_back(std::move(l));
  return out;
}

// Simple comma split (the tables of these tests have no quoted fields).
inline std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

inline bool is_png(const std::string& path) {
  const std::string s = read_file(path);
  return s.size() > 1000 && s.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

}  // namespace retro_tools_test
