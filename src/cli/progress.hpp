// Progress of long commands on stderr (gmapp plan, bench, control, perceive): a line per finished
// item with the elapsed time and an estimate of the time left, flushed also when stderr is not a
// terminal; on a terminal, a live line inside long items.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include <unistd.h>

namespace gmapp::cli {

class Progress {
 public:
  /// `lines`: print a line per finished item; `live` lines only where stderr is a terminal.
  Progress(std::string what, int total, bool lines, bool live)
      : what_(std::move(what)), total_(total), lines_(lines), live_(live && isatty(STDERR_FILENO)) {}

  /// Inside item k (0-based), at most every 0.25 s.
  void live(int k, const std::string& text) {
    if (!live_) return;
    const auto now = Clock::now();
    if (now - last_live_ < std::chrono::milliseconds(250)) return;
    last_live_ = now;
    std::fprintf(stderr, "\r%s %d/%d %s, %.0f s\033[K", what_.c_str(), k + 1, total_, text.c_str(), elapsed());
    std::fflush(stderr);
    shown_ = true;
  }

  /// Item k (0-based) finished with `status`.
  void done(int k, const std::string& status) {
    if (shown_) std::fprintf(stderr, "\r\033[K");
    shown_ = false;
    if (!lines_) return;
    const double e = elapsed(), left = k + 1 < total_ ? e / (k + 1) * (total_ - k - 1) : 0.0;
    std::fprintf(stderr, "%s %d/%d %s, %.1f s elapsed, about %.1f s left\n", what_.c_str(), k + 1, total_, status.c_str(), e,
                 left);
    std::fflush(stderr);
  }

  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  std::string what_;
  int total_;
  bool lines_, live_, shown_ = false;
  Clock::time_point t0_ = Clock::now(), last_live_{};
};

}  // namespace gmapp::cli
