// `retro view`: a trace as a 3D replay page (one self-contained HTML file; docs/viewer.md).
//
//   retro view out/catch.csv -o out/catch.html        open out/catch.html in a browser (offline)
//   retro view out/catch.csv -o c.html --stride 5      a replay frame every 5 ticks (default 10)
//   retro sim --view out/catch.html                    the same straight from a run
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "retro_tools/command.hpp"
#include "retro_tools/trace_csv.hpp"
#include "retro_tools/view_page.hpp"

namespace {

int run_view(int argc, char** argv) {
  CLI::App app{"Write a 3D replay of a trace (retro sim --trace) as one self-contained HTML page (three.js "
               "inlined from Debian's libjs-three; no network needed to view it)",
               "retro view"};
  std::string trace_path, output;
  retro::tools::ViewOptions options;
  app.add_option("trace", trace_path, "the trace CSV (retro sim --trace)")->required()->check(CLI::ExistingFile);
  app.add_option("-o,--output", output, "the HTML page to write")->required();
  app.add_option("--stride", options.stride_ticks, "one replay frame every N trace rows (default 10)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--title", options.title, "the page's heading (default: scenario and method)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints the message (or the help)
    return code == 0 ? 0 : 1;
  }
  std::vector<retro::tools::TraceRow> rows;
  retro::tools::TraceMeta meta;
  std::string err = retro::tools::read_trace_csv(trace_path, rows, meta);
  if (err.empty()) err = retro::tools::write_view_page(output, rows, meta, options);
  if (!err.empty()) {
    std::fprintf(stderr, "retro view: %s\n", err.c_str());
    return 1;
  }
  std::printf("wrote %s (%zu trace rows; open it in a browser)\n", output.c_str(), rows.size());
  return 0;
}

}  // namespace

RETRO_TOOL_COMMAND(view, "Write a 3D replay of a trace as one self-contained HTML page (three.js)", run_view)
