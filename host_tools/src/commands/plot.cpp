// `retro plot`: PNG figures (gnuplot) from a trace CSV or a sweep table.
//
//   retro plot out/catch.csv -o out/catch.png      a trace of `retro sim --trace` (the `retro sim --plot` figure)
//   retro plot out/sweep.csv -o out/sweep          a table of `retro sweep`: out/sweep-success.png,
//                                                  out/sweep-compute.png, out/sweep-vs-<parameter>.png,
//                                                  out/sweep-regret-vs-horizon.png (when T was swept)
//
// The kind of input is recognised from its header line. The trace figure is write_trace_plot's (the same
// code as `retro sim --plot`). Every PNG is written to a temporary name and renamed.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <string>
#include <vector>

#include "retro/sim/plant.hpp"
#include "retro_tools/catch_sim.hpp"
#include "retro_tools/trace_plot.hpp"
#include "retro_tools/command.hpp"
#include "retro_tools/gnuplot.hpp"
#include "retro_tools/sweep_table.hpp"

namespace {

using retro::tools::SweepRow;

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

// Methods in the order they first appear in the table.
std::vector<std::string> method_order(const std::vector<SweepRow>& rows) {
  std::vector<std::string> order;
  for (const auto& r : rows)
    if (std::find(order.begin(), order.end(), r.summary.method) == order.end()) order.push_back(r.summary.method);
  return order;
}

int plot_trace(const std::string& input, const std::string& png) {
  std::vector<retro::tools::TraceRow> rows;
  retro::tools::TraceMeta meta;
  std::string err = retro::tools::read_trace_csv(input, rows, meta);
  if (!err.empty()) {
    std::fprintf(stderr, "retro plot: %s\n", err.c_str());
    return 1;
  }
  if (rows.empty()) {
    std::fprintf(stderr, "retro plot: %s: no rows to plot\n", input.c_str());
    return 1;
  }
  // the figure's title: what the trace says (the recorded run's name and method, if it has the meta lines)
  retro::tools::ThrowSummary s;
  s.scenario = meta.present ? meta.scenario.name : input;
  s.method = meta.present ? meta.method : "method not recorded";
  double miss = std::numeric_limits<double>::infinity();
  for (const auto& r : rows) {
    if (r.ball_phase == static_cast<int>(retro::sim::BallPhase::caught)) s.caught = true;
    if (r.ball_phase == static_cast<int>(retro::sim::BallPhase::flying)) miss = std::min(miss, (r.tcp - r.ball).norm());
  }
  s.miss_distance_m = std::isfinite(miss) ? miss : -1.0;
  err = retro::tools::write_trace_plot(png, rows, s);
  if (!err.empty()) {
    std::fprintf(stderr, "retro plot: %s\n", err.c_str());
    return 2;
  }
  std::printf("wrote %s (trace: %zu ticks, %s, %s, closest approach %.1f mm)\n", png.c_str(), rows.size(),
              s.method.c_str(), s.caught ? "caught" : "not caught", s.miss_distance_m * 1e3);
  return 0;
}

// Bar chart: throws caught per method, with "k of n" labels.
std::string success_script(const std::vector<SweepRow>& rows, std::string& summary) {
  const auto order = method_order(rows);
  std::map<std::string, std::pair<int, int>> count;
  std::set<std::uint32_t> throws, points;
  for (const auto& r : rows) {
    auto& c = count[r.summary.method];
    c.first += r.summary.caught ? 1 : 0;
    c.second += 1;
    throws.insert(r.throw_index);
    points.insert(r.point);
  }
  std::ostringstream d, g;
  int max_n = 1;
  d << "$success << EOD\n";
  for (const auto& m : order) {
    const auto [k, n] = count[m];
    max_n = std::max(max_n, n);
    d << '"' << m << "\" " << k << ' ' << n << '\n';
    summary += "  " + m + ": caught " + std::to_string(k) + " of " + std::to_string(n) + "\n";
  }
  d << "EOD\n";
  g << d.str() << "set title 'Catch success per method (" << throws.size() << " throws x " << points.size()
    << " parameter points)'\n"
    << "set ylabel 'throws (count)'\nset xlabel 'method'\nset grid ytics\nset key top right\n"
    << "set yrange [0:" << (max_n * 1.2) << "]\nset xrange [-0.6:" << (static_cast<double>(order.size()) - 0.4)
    << "]\nset boxwidth 0.6\n"
    << "plot $success using 0:3:xtic(1) with boxes fs solid 0.2 lc rgb 'gray40' title 'thrown', "
    << "'' using 0:2 with boxes fs solid 0.8 lc rgb '#1f77b4' title 'caught', "
    << "'' using 0:2:(sprintf('%d of %d', $2, $3)) with labels offset 0,0.8 notitle\n";
  return g.str();
}

// Compute time per throw per method: the sum of tick compute times (ms) and the worst tick (us).
std::string compute_script(const std::vector<SweepRow>& rows) {
  const auto order = method_order(rows);
  std::set<std::uint32_t> points, throws;
  for (const auto& r : rows) {
    points.insert(r.point);
    throws.insert(r.throw_index);
  }
  // one line per method through the throws when there is one parameter point, else points only
  const std::string style = points.size() > 1 ? "points pt 7 ps 0.7" : "linespoints pt 7 ps 0.7";
  std::ostringstream g, names;
  g << "$compute << EOD\n";
  for (std::size_t i = 0; i < order.size(); ++i) {
    names << (i ? " " : "") << order[i];
    for (const auto& r : rows)
      if (r.summary.method == order[i])
        g << r.throw_index << ' ' << num(r.summary.compute_ms_total) << ' ' << num(r.summary.tick_us_max) << '\n';
    g << "\n\n";
  }
  g << "EOD\n"
    << "names = " << retro::tools::gnuplot_quote(names.str()) << "\n"
    << "set multiplot layout 2,1 title 'Computation time per throw per method'\n"
    << "set grid\nset key outside right\nset logscale y\nset xlabel 'throw index'\nset offsets 0.3, 0.3, 0, 0\n"
    << (throws.size() <= 20 ? "set xtics 1\n" : "")
    << "set ylabel 'controller compute per throw (ms, sum over ticks)'\n"
    << "plot for [i=0:" << (order.size() - 1) << "] $compute index i using 1:2 with " << style << " title word(names, i+1)\n"
    << "set ylabel 'worst tick compute (us)'\n"
    << "plot for [i=0:" << (order.size() - 1) << "] $compute index i using 1:3 with " << style << " title word(names, i+1)\n"
    << "unset multiplot\n";
  return g.str();
}

struct Param {
  const char* name;
  const char* label;
  double SweepRow::*field;
};
constexpr Param kParams[] = {
    {"kl_threshold", "lambda = controller.kl_threshold (nats)", &SweepRow::kl_threshold},
    {"eta", "eta = planner.retro_paper.eta (cost units)", &SweepRow::eta},
    {"noise_std_m", "camera.noise_std_m (m)", &SweepRow::noise_std_m},
};

// Success rate and mean regret per method against one swept parameter (averaged over throws and the
// other parameters).
std::string param_script(const std::vector<SweepRow>& rows, const Param& p, std::string& summary) {
  const auto order = method_order(rows);
  std::ostringstream g, names;
  std::set<double> values;
  bool any_regret = false;
  g << "$vs << EOD\n";
  for (std::size_t i = 0; i < order.size(); ++i) {
    names << (i ? " " : "") << order[i];
    std::map<double, std::tuple<int, int, double, int>> agg;  // caught, n, regret sum, regret n
    for (const auto& r : rows) {
      if (r.summary.method != order[i]) continue;
      auto& a = agg[r.*p.field];
      values.insert(r.*p.field);
      std::get<0>(a) += r.summary.caught ? 1 : 0;
      std::get<1>(a) += 1;
      if (r.summary.regret) {
        std::get<2>(a) += *r.summary.regret;
        std::get<3>(a) += 1;
        any_regret = true;
      }
    }
    for (const auto& [v, a] : agg) {
      const double rate = 100.0 * std::get<0>(a) / std::get<1>(a);
      g << num(v) << ' ' << num(rate) << ' ' << (std::get<3>(a) ? num(std::get<2>(a) / std::get<3>(a)) : "NaN")
        << '\n';
      summary += "  " + order[i] + " " + p.name + "=" + num(v) + ": success " + num(rate) + "%\n";
    }
    g << "\n\n";
  }
  const double lo = *values.begin(), hi = *values.rbegin();
  const bool log_x = lo > 0 && hi / lo >= 10;
  char range[128];
  if (log_x)
    std::snprintf(range, sizeof range, "set xrange [%.9g:%.9g]\n", lo / 1.5, hi * 1.5);
  else
    std::snprintf(range, sizeof range, "set xrange [%.9g:%.9g]\n", lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo));
  g << "EOD\n"
    << "names = " << retro::tools::gnuplot_quote(names.str()) << "\n"
    << "set datafile missing 'NaN'\n"
    << "set multiplot layout " << (any_regret ? 2 : 1) << ",1 title 'Catch success" << (any_regret ? " and regret" : "")
    << " against " << p.name << (any_regret ? "" : " (no regret: the table has no oracle rows)") << "'\n"
    << "set grid\nset key outside right\n" << (log_x ? "set logscale x\n" : "") << range
    << "set xlabel '" << p.label << "'\n"
    << "set ylabel 'throws caught (%)'\nset yrange [0:105]\n"
    << "plot for [i=0:" << (order.size() - 1) << "] $vs index i using 1:2 with linespoints pt 7 title word(names, i+1)\n"
    << "set ylabel 'mean regret J - J_oracle (cost units)'\nset autoscale y\n";
  if (any_regret)
    g << "plot for [i=0:" << (order.size() - 1) << "] $vs index i using 1:3 with linespoints pt 7 title word(names, i+1)\n";
  g << "unset multiplot\n";
  return g.str();
}

// The middle value (the mean of the two middle values for an even count); NaN for none.
double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// A symmetric-log y axis (gnuplot: nonlinear via asinh) for `values`, with decade tics: regrets span from
// about -1e-4 (a method that does a little better than the oracle on a throw) to about 1e4 (one that
// misses), so neither a linear axis (the small ones vanish) nor a log axis (the negative ones vanish)
// shows them. Linear within the smallest decade of the data, logarithmic beyond.
std::string symlog_y(const std::vector<double>& values) {
  double small = std::numeric_limits<double>::infinity(), pos = 0, neg = 0;
  for (const double v : values) {
    if (!std::isfinite(v)) continue;
    if (v != 0.0) small = std::min(small, std::abs(v));
    pos = std::max(pos, v);
    neg = std::max(neg, -v);
  }
  if (!std::isfinite(small)) return "set autoscale y\n";  // all zero: nothing to stretch
  const int k0 = static_cast<int>(std::floor(std::log10(small)));
  const int kp = pos > 0 ? static_cast<int>(std::ceil(std::log10(pos))) : k0;
  const int kn = neg > 0 ? static_cast<int>(std::ceil(std::log10(neg))) : k0 - 1;
  const double scale = std::pow(10.0, k0);
  std::ostringstream g, tics;
  tics << "'0' 0";
  for (int k = k0; k <= std::max(kp, kn); ++k) {
    char t[64];
    if (k <= kp) {
      std::snprintf(t, sizeof t, ", '%g' %.9g", std::pow(10.0, k), std::pow(10.0, k));
      tics << t;
    }
    if (k <= kn && neg > 0) {
      std::snprintf(t, sizeof t, ", '-%g' %.9g", std::pow(10.0, k), -std::pow(10.0, k));
      tics << t;
    }
  }
  g << "set nonlinear y via asinh(y/" << num(scale) << ") inverse " << num(scale) << "*sinh(y)\n"
    << "set ytics (" << tics.str() << ")\n"
    << "set yrange [" << (neg > 0 ? num(-std::pow(10.0, kn)) : "0") << ":" << num(std::pow(10.0, kp)) << "]\n";
  return g.str();
}

// The paper's third result: median regret and median control-cost difference against the oracle (at the
// same T: fill_regret pairs rows of the same point) per method against the planner's horizon T, over
// the throws and the other parameters; a first panel gives the catch rate. Medians, not means: a few
// missed throws have regrets orders of magnitude above the rest and would set a mean alone. The oracle
// (zero by definition) is left out of the regret panels but listed in the summary.
std::string horizon_script(const std::vector<SweepRow>& rows, std::string& summary) {
  const std::string oracle = retro::control::to_string(retro::control::Method::oracle);
  std::vector<std::string> order;
  for (const auto& m : method_order(rows))
    if (m != oracle) order.push_back(m);
  std::set<int> horizons;
  for (const auto& r : rows) horizons.insert(r.horizon_steps);
  std::ostringstream g, names;
  std::vector<double> plotted_regret, plotted_control;  // for the axes
  g << "$hz << EOD\n";
  auto block = [&](const std::string& m, bool plotted) {
    for (const int t : horizons) {
      std::vector<double> regret, control;
      int caught = 0, n = 0;
      for (const auto& r : rows) {
        if (r.summary.method != m || r.horizon_steps != t) continue;
        ++n;
        caught += r.summary.caught ? 1 : 0;
        if (r.summary.regret) regret.push_back(*r.summary.regret);
        if (r.summary.control_cost_difference) control.push_back(*r.summary.control_cost_difference);
      }
      if (n == 0) continue;
      const double mr = median(regret), mc = median(control), rate = 100.0 * caught / n;
      if (plotted) {
        plotted_regret.push_back(mr);
        plotted_control.push_back(mc);
      }
      if (plotted)
        g << t << ' ' << num(rate) << ' ' << (std::isnan(mr) ? "NaN" : num(mr)) << ' '
          << (std::isnan(mc) ? "NaN" : num(mc)) << '\n';
      summary += "  " + m + " T=" + std::to_string(t) + ": median regret " + (std::isnan(mr) ? "-" : num(mr)) +
                 ", median control-cost difference " + (std::isnan(mc) ? "-" : num(mc)) + ", caught " +
                 std::to_string(caught) + " of " + std::to_string(n) + "\n";
    }
    if (plotted) g << "\n\n";
  };
  for (std::size_t i = 0; i < order.size(); ++i) {
    names << (i ? " " : "") << order[i];
    block(order[i], true);
  }
  block(oracle, false);
  std::ostringstream tics;
  for (const int t : horizons) tics << (tics.tellp() > 0 ? ", " : "") << t;
  const double lo = *horizons.begin(), hi = *horizons.rbegin();
  char range[96];
  std::snprintf(range, sizeof range, "set xrange [%.9g:%.9g]\n", lo / 1.25, hi * 1.25);
  const std::string plot = "plot for [i=0:" + std::to_string(order.size() - 1) + "] $hz index i using 1:";
  g << "EOD\n"
    << "names = " << retro::tools::gnuplot_quote(names.str()) << "\n"
    << "set datafile missing 'NaN'\n"
    << "set multiplot layout 3,1 title 'Against the oracle at the same horizon T (medians over the throws)'\n"
    << "set grid\nset key outside right\nset logscale x 2\n" << range << "set xtics (" << tics.str() << ")\n"
    << "set xlabel 'planner horizon T = planner.horizon_steps (knots)'\n"
    << "set ylabel 'throws caught (%)'\nset yrange [0:105]\n"
    << plot << "2 with linespoints pt 7 lw 2 title word(names, i+1)\n"
    << symlog_y(plotted_regret) << "set ylabel 'median regret J - J_oracle (symmetric log)'\n"
    << plot << "3 with linespoints pt 7 lw 2 title word(names, i+1)\n"
    << "unset nonlinear y\n" << symlog_y(plotted_control)
    << "set ylabel 'median control-cost difference (symmetric log)'\n"
    << plot << "4 with linespoints pt 7 lw 2 title word(names, i+1)\n"
    << "unset multiplot\n";
  return g.str();
}

int plot_sweep(const std::string& input, const std::string& prefix) {
  std::vector<SweepRow> rows;
  const std::string err = retro::tools::read_sweep_table(input, rows);
  if (!err.empty()) {
    std::fprintf(stderr, "retro plot: %s\n", err.c_str());
    return 1;
  }
  if (rows.empty()) {
    std::fprintf(stderr, "retro plot: %s: the table has no rows\n", input.c_str());
    return 1;
  }
  std::vector<std::pair<std::string, std::string>> figures;  // png, script
  std::string summary;
  figures.emplace_back(prefix + "-success.png", success_script(rows, summary));
  figures.emplace_back(prefix + "-compute.png", compute_script(rows));
  for (const auto& p : kParams) {
    std::set<double> values;
    for (const auto& r : rows) values.insert(r.*p.field);
    if (values.size() > 1) figures.emplace_back(prefix + "-vs-" + p.name + ".png", param_script(rows, p, summary));
  }
  {
    std::set<int> horizons;
    bool any_regret = false, any_method = false;
    for (const auto& r : rows) {
      horizons.insert(r.horizon_steps);
      any_regret = any_regret || r.summary.regret.has_value();
      any_method = any_method || r.summary.method != retro::control::to_string(retro::control::Method::oracle);
    }
    // the figure needs T swept, oracle rows to compare with, and a method other than the oracle
    if (horizons.size() > 1 && any_regret && any_method)
      figures.emplace_back(prefix + "-regret-vs-horizon.png", horizon_script(rows, summary));
    else if (horizons.size() > 1)
      summary += "  no " + prefix + "-regret-vs-horizon.png: the table needs oracle rows and another method\n";
  }
  for (const auto& [png, script] : figures) {
    const bool success = png.find("-success") != std::string::npos;
    const int height = success ? 700 : png.find("-regret-vs-horizon") != std::string::npos ? 1100 : 900;  // 3 panels
    const std::string e = retro::tools::run_gnuplot_png(png, script, 1200, height);
    if (!e.empty()) {
      std::fprintf(stderr, "retro plot: %s\n", e.c_str());
      return 2;
    }
    std::printf("wrote %s\n", png.c_str());
  }
  std::printf("%s", summary.c_str());
  return 0;
}

int run_plot(int argc, char** argv) {
  CLI::App app{
      "PNG figures (gnuplot) from a trace CSV (retro sim --trace) or a sweep table (retro sweep).\n"
      "Trace: the retro sim --plot figure (side and top views, joints, TCP-to-ball distance).\n"
      "Sweep: <prefix>-success.png (caught per method, counts), <prefix>-compute.png (compute time per throw\n"
      "per method), <prefix>-vs-<parameter>.png (success rate and mean regret against each swept\n"
      "parameter: kl_threshold, eta, noise_std_m), and with the horizon swept (retro sweep --horizon)\n"
      "<prefix>-regret-vs-horizon.png (catch rate, median regret and median control-cost difference against\n"
      "the oracle at the same T, per method).",
      "retro plot"};
  std::string input, output;
  app.add_option("input", input, "a trace CSV or a sweep table CSV (recognised from the header)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("-o,--output", output,
                 "trace: the PNG (default: input with .png); sweep: the file name prefix (default: input without .csv)");
  CLI11_PARSE(app, argc, argv);
  std::string header;
  {
    std::ifstream f(input);
    if (!f || !std::getline(f, header)) {
      std::fprintf(stderr, "retro plot: %s:1: header: empty file\n", input.c_str());
      return 1;
    }
  }
  std::string stem = input;
  if (stem.size() > 4 && stem.compare(stem.size() - 4, 4, ".csv") == 0) stem.resize(stem.size() - 4);
  if (header.rfind("t_s,state,", 0) == 0) return plot_trace(input, output.empty() ? stem + ".png" : output);
  if (header.rfind("job,point,", 0) == 0) return plot_sweep(input, output.empty() ? stem : output);
  std::fprintf(stderr,
               "retro plot: %s:1: header: neither a trace (t_s,state,...) nor a sweep table (job,point,...)\n",
               input.c_str());
  return 1;
}

}  // namespace

RETRO_TOOL_COMMAND(plot, "PNG figures from a trace CSV or a sweep table (gnuplot)", run_plot)
