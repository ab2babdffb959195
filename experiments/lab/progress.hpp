// Progress on stderr for loops longer than a few seconds: "[workspace] 120 /
// 600, 14 s, about 56 s left". Silent for the first `quiet_s`; then on a
// terminal one line rewritten at most once a second, elsewhere (a log) a new
// line every 10 s. Thread-safe: tick() may be called from workers.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <ostream>
#include <string>

namespace ppcm::experiments {

class Progress {
 public:
  Progress(std::ostream* out, bool terminal, double quiet_s = 3.0)
      : out_(out), terminal_(terminal), quiet_s_(quiet_s) {}

  // A new task of `total` steps (0: unknown) named e.g. "workspace: order 1-2-3".
  void start(const std::string& label, long total);
  void tick(long steps = 1);
  void finish();  // ends the line if one was written

 private:
  void print_locked(bool final_line);

  std::ostream* out_;  // null: silent
  bool terminal_;
  double quiet_s_;
  std::mutex mutex_;
  std::string label_;
  long total_ = 0;
  std::atomic<long> done_{0};
  std::chrono::steady_clock::time_point start_, last_print_;
  bool printed_ = false;
};

}  // namespace ppcm::experiments
