#pragma once
// Plain number files (the GMM parameter file format): whitespace-separated numbers, '#' starts a comment
// that runs to the end of the line. Header-only so that tests can read the shipped data files too.
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace retro::tools {

// Reads every number of `path` into `out`. On failure returns false and sets `error` to a message that
// names the file, the line and the offending token.
inline bool read_number_file(const std::string& path, std::vector<double>& out, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open";
    return false;
  }
  out.clear();
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string token;
    while (ls >> token) {
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0' || errno == ERANGE) {
        error = path + ":" + std::to_string(line_no) + ": not a number: '" + token + "'";
        return false;
      }
      out.push_back(v);
    }
  }
  return true;
}

}  // namespace retro::tools
