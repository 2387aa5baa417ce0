#pragma once
// The progress line of every long command (`retro sweep`, `timing`, `sim --random`, `tune`, `fit-gmm`),
// on stderr, in one style:
//
//   retro sweep: 12/40 runs (30%), 3.1 s elapsed, 3.9 runs/s, about 7 s left
//
// On a terminal the line is redrawn in place (at most 4 times a second) and ended by finish(). Not on a
// terminal, nothing is printed unless the command was given --progress: then one line about every
// second (and the final one), so that a log file or a batch scheduler's output shows how far it got.
// The time left is (total - done) / rate at the current average rate.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace retro::tools {

class ProgressLine {
 public:
  // label: the line's start ("retro sweep"); unit: what is counted ("runs", "throws"); total: how many
  // there will be (0: unknown; then neither percentage nor time left); forced: --progress was given.
  ProgressLine(std::string label, std::string unit, std::uint64_t total, bool forced, std::FILE* out = stderr);
  ~ProgressLine();  // ends a line already drawn (finish() if not yet called)
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  // done of total so far; prints when it is time to (cheap otherwise: one clock read). One thread.
  void update(std::uint64_t done);
  // Before the command prints a line of its own on a terminal: erases the progress line (the next update
  // draws it again at once). Does nothing off a terminal.
  void clear();
  // The final line (always printed when enabled; once).
  void finish(std::uint64_t done);
  [[nodiscard]] bool enabled() const { return enabled_; }
  // The text of the line for `done` after `elapsed_s` (what update prints, without the redraw codes).
  [[nodiscard]] std::string text(std::uint64_t done, double elapsed_s) const;

 private:
  void print(std::uint64_t done, double elapsed_s, bool last);
  std::string label_, unit_;
  std::uint64_t total_ = 0;
  std::FILE* out_ = nullptr;
  bool enabled_ = false, tty_ = false, finished_ = false, printed_ = false;
  std::chrono::steady_clock::time_point start_;
  double last_print_s_ = -1e9;
  std::uint64_t last_done_ = 0;
};

}  // namespace retro::tools
