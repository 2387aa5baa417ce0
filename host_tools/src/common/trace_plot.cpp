// The PNG of one traced catch (see retro_tools/trace_plot.hpp). The data goes inline as gnuplot
// datablocks, so run_gnuplot_png's script is the only temporary file and every name is quoted once.
#include "retro_tools/trace_plot.hpp"

#include <cstdio>
#include <sstream>

#include "retro_tools/gnuplot.hpp"

namespace retro::tools {

std::string write_trace_plot(const std::string& png_path, const std::vector<TraceRow>& rows,
                             const ThrowSummary& summary) {
  std::ostringstream g;
  g.precision(9);
  // $ticks: t, tcp xyz, ball xyz (in flight or caught, else NaN), q1..q7, |tcp - ball|
  g << "$ticks << EOD\n";
  for (const auto& r : rows) {
    g << r.t_s << ' ' << r.tcp.x() << ' ' << r.tcp.y() << ' ' << r.tcp.z() << ' ';
    if (r.ball_phase == static_cast<int>(sim::BallPhase::flying) ||
        r.ball_phase == static_cast<int>(sim::BallPhase::caught))
      g << r.ball.x() << ' ' << r.ball.y() << ' ' << r.ball.z();
    else
      g << "NaN NaN NaN";
    for (int i = 0; i < 7; ++i) g << ' ' << r.q(i);
    g << ' ' << (r.tcp - r.ball).norm() << '\n';
  }
  g << "EOD\n";
  // $intercepts: the predicted intercept each time it changed (t, x, y, z)
  g << "$intercepts << EOD\n";
  Eigen::Vector3d last(1e9, 1e9, 1e9);
  bool any = false;
  for (const auto& r : rows) {
    if (!r.has_intercept || (r.intercept - last).norm() < 1e-6) continue;
    last = r.intercept;
    any = true;
    g << r.t_s << ' ' << r.intercept.x() << ' ' << r.intercept.y() << ' ' << r.intercept.z() << '\n';
  }
  if (!any) g << "NaN NaN NaN NaN\n";  // an empty datablock is a gnuplot error; a missing point is not
  g << "EOD\n";
  char title[512];
  std::snprintf(title, sizeof title, "%s, %s: %s, miss %.1f mm", summary.scenario.c_str(), summary.method.c_str(),
                summary.caught ? "caught" : "not caught", summary.miss_distance_m * 1e3);
  g << "set datafile missing 'NaN'\n"
    << "set multiplot layout 2,2 title " << gnuplot_quote(title) << "\n"
    << "set grid\nset key top right\n"
    << "set title 'Side view (x-z)'\nset xlabel 'x (m)'\nset ylabel 'z (m)'\nset size ratio -1\n"
    << "plot $ticks using 5:7 with lines lw 2 title 'ball', "
    << "$ticks using 2:4 with lines lw 2 title 'TCP', "
    << "$intercepts using 2:4 with points pt 7 ps 0.8 title 'predicted intercept'\n"
    << "set title 'Top view (x-y)'\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
    << "plot $ticks using 5:6 with lines lw 2 title 'ball', "
    << "$ticks using 2:3 with lines lw 2 title 'TCP', "
    << "$intercepts using 2:3 with points pt 7 ps 0.8 title 'predicted intercept'\n"
    << "set size noratio\n"
    << "set title 'Joint trajectories'\nset xlabel 'time (s)'\nset ylabel 'joint angle (rad)'\n"
    << "plot for [i=1:7] $ticks using 1:(column(7+i)) with lines lw 1.5 title sprintf('q%d', i)\n"
    << "set title 'TCP-to-ball distance'\nset xlabel 'time (s)'\nset ylabel 'distance (m)'\n"
    << "set logscale y\n"
    << "plot $ticks using 1:15 with lines lw 2 title '|TCP - ball| (m)'\n"
    << "unset logscale y\nunset multiplot\n";
  return run_gnuplot_png(png_path, g.str(), 1400, 1000);
}

}  // namespace retro::tools
