// Progress reporting for long work: a bar with rate and ETA on a terminal, plain log lines otherwise.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>

namespace ha2g {

class Progress {
 public:
  // `total` units of work labelled `label`; `enabled=false` prints nothing (quiet mode).
  Progress(std::string label, int64_t total, bool enabled = true);
  ~Progress();
  // Advances by `n` units; `extra` is appended (e.g. running losses).
  void step(int64_t n = 1, const std::string& extra = "");
  void finish(const std::string& extra = "");
  double elapsed_s() const;

 private:
  void draw(bool final_line, const std::string& extra);
  std::string label_;
  int64_t total_, done_ = 0, drawn_done_ = -1;
  bool enabled_, tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

// Formats seconds as "1h02m", "3m05s" or "4.2s".
std::string format_duration(double seconds);

}  // namespace ha2g
