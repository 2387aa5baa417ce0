// The progress line of the long commands (see retro_tools/progress.hpp).
#include "retro_tools/progress.hpp"

#include <unistd.h>

namespace retro::tools {

ProgressLine::ProgressLine(std::string label, std::string unit, std::uint64_t total, bool forced, std::FILE* out)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), out_(out) {
  tty_ = ::isatty(::fileno(out_)) != 0;
  enabled_ = tty_ || forced;
  start_ = std::chrono::steady_clock::now();
}

ProgressLine::~ProgressLine() {
  if (enabled_ && !finished_ && printed_) finish(last_done_);
}

std::string ProgressLine::text(std::uint64_t done, double elapsed_s) const {
  char buf[256];
  std::string s = label_ + ": ";
  if (total_ > 0) {
    std::snprintf(buf, sizeof buf, "%llu/%llu %s (%.0f%%)", static_cast<unsigned long long>(done),
                  static_cast<unsigned long long>(total_), unit_.c_str(),
                  100.0 * static_cast<double>(done) / static_cast<double>(total_));
  } else {
    std::snprintf(buf, sizeof buf, "%llu %s", static_cast<unsigned long long>(done), unit_.c_str());
  }
  s += buf;
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  std::snprintf(buf, sizeof buf, ", %.1f s elapsed, %.3g %s/s", elapsed_s, rate, unit_.c_str());
  s += buf;
  if (total_ > 0 && done < total_) {
    if (done > 0) {
      std::snprintf(buf, sizeof buf, ", about %.0f s left", static_cast<double>(total_ - done) / rate);
      s += buf;
    } else {
      s += ", time left not known yet";
    }
  }
  return s;
}

void ProgressLine::print(std::uint64_t done, double elapsed_s, bool last) {
  const std::string t = text(done, elapsed_s);
  if (tty_)
    std::fprintf(out_, "\r%s\033[K%s", t.c_str(), last ? "\n" : "");
  else
    std::fprintf(out_, "%s\n", t.c_str());
  std::fflush(out_);
  last_print_s_ = elapsed_s;
  printed_ = true;
}

void ProgressLine::update(std::uint64_t done) {
  last_done_ = done;
  if (!enabled_ || finished_) return;
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (t - last_print_s_ < (tty_ ? 0.25 : 1.0)) return;
  print(done, t, false);
}

void ProgressLine::clear() {
  if (!enabled_ || finished_ || !tty_) return;
  std::fprintf(out_, "\r\033[K");
  std::fflush(out_);
  last_print_s_ = -1e9;
}

void ProgressLine::finish(std::uint64_t done) {
  last_done_ = done;
  if (!enabled_ || finished_) return;
  finished_ = true;
  print(done, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(), true);
}

}  // namespace retro::tools
