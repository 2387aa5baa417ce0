#pragma once
// The PNG of one traced catch (`retro sim --plot`): side and top views of the ball, the TCP and the
// predicted intercepts, the joint angles, and the TCP-to-ball distance.
#include <string>
#include <vector>

#include "retro_tools/catch_sim.hpp"
#include "retro_tools/trace_csv.hpp"

namespace retro::tools {

// PNG through run_gnuplot_png (gnuplot.hpp); empty on success, else "<png>: <problem>".
[[nodiscard]] std::string write_trace_plot(const std::string& png_path, const std::vector<TraceRow>& rows,
                                           const ThrowSummary& summary);

}  // namespace retro::tools
