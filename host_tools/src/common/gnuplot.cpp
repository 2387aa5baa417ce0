// gnuplot runner (see retro_tools/gnuplot.hpp).
#include "retro_tools/gnuplot.hpp"

#include <cstdio>
#include <fstream>

namespace retro::tools {
namespace {
std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

std::string gnuplot_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') q += '\'';
    q += c;
  }
  return q + "'";
}

std::string run_gnuplot_png(const std::string& png_path, const std::string& script, int width_px, int height_px) {
  const std::string script_path = png_path + ".gp.tmp";
  const std::string tmp_png = png_path + ".tmp";
  {
    std::ofstream g(script_path);
    if (!g) return png_path + ": cannot write the gnuplot script";
    g << "set terminal pngcairo size " << width_px << "," << height_px << " font ',11' noenhanced\n"
      << "set output " << gnuplot_quote(tmp_png) << "\n"
      << script << "\nunset output\n";
    if (!g) return png_path + ": cannot write the gnuplot script";
  }
  const std::string cmd = "gnuplot " + shell_quote(script_path) + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) {
    std::remove(script_path.c_str());
    return png_path + ": cannot run gnuplot";
  }
  std::string output;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) output += buf;
  const int rc = pclose(p);
  std::remove(script_path.c_str());
  if (rc != 0) {
    std::remove(tmp_png.c_str());
    return png_path + ": gnuplot failed (is gnuplot-nox installed?): " + output;
  }
  if (std::rename(tmp_png.c_str(), png_path.c_str()) != 0) {
    std::remove(tmp_png.c_str());
    return png_path + ": cannot rename " + tmp_png;
  }
  return "";
}

}  // namespace retro::tools
