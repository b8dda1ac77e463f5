// Progress bar implementation (see progress.h).
#include "common/progress.h"

#include <unistd.h>

#include <cstdio>

namespace ha2g {

std::string format_duration(double s) {
  char buf[64];
  if (s < 0) s = 0;
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) / 60) % 60);
  }
  return buf;
}

Progress::Progress(std::string label, int64_t total, bool enabled)
    : label_(std::move(label)), total_(total), enabled_(enabled), tty_(::isatty(STDERR_FILENO) != 0) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

Progress::~Progress() {
  if (!finished_ && enabled_ && tty_ && done_ > 0) std::fputc('\n', stderr);
}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::step(int64_t n, const std::string& extra) {
  done_ += n;
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_draw_).count();
  // Terminals get a redraw at most 10x per second; logs a line at most every 10 s.
  if ((tty_ && since >= 0.1) || (!tty_ && since >= 10.0) || done_ >= total_) {
    last_draw_ = now;
    draw(false, extra);
  }
}

void Progress::finish(const std::string& extra) {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  // A log already has the 100% line from step(); a terminal only needs the line ended.
  if (drawn_done_ == done_ && extra.empty()) {
    if (tty_) std::fputc('\n', stderr);
    return;
  }
  draw(true, extra);
}

void Progress::draw(bool final_line, const std::string& extra) {
  drawn_done_ = done_;
  double el = elapsed_s();
  double frac = total_ > 0 ? double(done_) / double(total_) : 1.0;
  if (frac > 1) frac = 1;
  double eta = (done_ > 0 && frac < 1) ? el / frac - el : 0;
  if (tty_) {
    const int width = 30;
    int fill = int(frac * width);
    std::string bar(size_t(fill), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %lld/%lld %3.0f%% %s ETA %s %s\033[K", label_.c_str(), bar.c_str(),
                 (long long)done_, (long long)total_, frac * 100, format_duration(el).c_str(),
                 format_duration(eta).c_str(), extra.c_str());
    if (final_line) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "%s: %lld/%lld (%.0f%%) elapsed %s eta %s %s\n", label_.c_str(), (long long)done_,
                 (long long)total_, frac * 100, format_duration(el).c_str(), format_duration(eta).c_str(),
                 extra.c_str());
  }
  std::fflush(stderr);
}

}  // namespace ha2g
