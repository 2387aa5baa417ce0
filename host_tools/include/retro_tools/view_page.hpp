#pragma once
// The 3D replay of a catch as one self-contained HTML page (`retro view`, `retro sim --view`): three.js
// and its OrbitControls (Debian's libjs-three) and the page's script are inlined, the data embedded as
// JSON, so the page opens offline from a file. Every position in the page comes from here: the link
// frames and collision spheres through the arm model's forward kinematics of the recorded joint angles,
// the ball and TCP from the trace, the intercept covariance's ellipsoid axes from its eigen-decomposition;
// the page's script only places and draws them. Page contract (docs/viewer.md): "#t=<s>" opens paused at
// that time; the element #retro-status holds a JSON status (ok, errors, t, camera matrices, canvas size).
#include <string>
#include <vector>

#include "retro_tools/trace_csv.hpp"

namespace retro::tools {

struct ViewOptions {
  std::string title;           // the page's heading (default: "<scenario>, <method>" from the meta)
  int stride_ticks = 10;       // one replay frame every this many trace rows (the last row always kept)
  std::string three_js_dir;    // where three.min.js and examples/js/controls/OrbitControls.js are; empty:
                               // $RETRO_THREE_JS_DIR, else the directory found at configure time
};

// The directory of Debian's libjs-three that write_view_page reads (see ViewOptions::three_js_dir).
[[nodiscard]] std::string default_three_js_dir();

// Writes the page to `path` (path.tmp, then renamed). Empty on success, else the error: no rows ("the trace
// has no rows"), stride_ticks < 1, a missing three.js ("<file>: cannot read three.js (Debian package
// libjs-three: apt-get install libjs-three)"), or a file that cannot be written.
[[nodiscard]] std::string write_view_page(const std::string& path, const std::vector<TraceRow>& rows,
                                          const TraceMeta& meta, const ViewOptions& options);

}  // namespace retro::tools
