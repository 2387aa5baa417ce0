// gnuplot runner (see retro_tools/gnuplot.hpp).
#include "retro_tools/gnuplot.hpp"

#include <cstdio>
#include <sstream>

#include "retro_tools/atomic_file.hpp"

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
  // the PNG: gnuplot writes the output's unique temporary, committed only when it succeeded
  AtomicFile png(png_path);
  if (!png.error().empty()) return png.error();
  // the script: a unique temporary next to it too (never committed; removed when this returns)
  AtomicFile script_file(png_path + ".gp");
  std::ostringstream g;
  g << "set terminal pngcairo size " << width_px << "," << height_px << " font ',11' noenhanced\n"
    << "set output " << gnuplot_quote(png.temp_path()) << "\n"
    << script << "\nunset output\n";
  if (!script_file.write(g.str())) return png_path + ": cannot write the gnuplot script: " + script_file.error();
  const std::string cmd = "gnuplot " + shell_quote(script_file.temp_path()) + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return png_path + ": cannot run gnuplot";
  std::string output;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) output += buf;
  const int rc = pclose(p);
  if (rc != 0) return png_path + ": gnuplot failed (is gnuplot-nox installed?): " + output;
  return png.commit();
}

}  // namespace retro::tools
