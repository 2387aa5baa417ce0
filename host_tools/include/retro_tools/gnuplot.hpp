#pragma once
// Runs gnuplot on a script and writes one PNG: every plot of the tools (`retro plot`, the trace plot of
// `retro sim --plot`) goes through it. The script gets the pngcairo terminal and the output file
// prepended; data goes inline as gnuplot datablocks ($name << EOD ... EOD), so only the script is a
// temporary file. The PNG is written atomically (retro_tools/atomic_file.hpp: gnuplot writes a unique
// temporary, which is synced and renamed only when gnuplot succeeded), so a failed run leaves no half
// image and no temporary.
#include <string>

namespace retro::tools {

// Empty on success, else "<png>: <problem>" (gnuplot missing, its error output).
[[nodiscard]] std::string run_gnuplot_png(const std::string& png_path, const std::string& script, int width_px = 1200,
                                          int height_px = 800);

// A gnuplot single-quoted string literal of s (quotes doubled).
[[nodiscard]] std::string gnuplot_quote(const std::string& s);

}  // namespace retro::tools
