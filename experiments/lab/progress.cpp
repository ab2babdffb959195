#include "progress.hpp"

#include <cstdio>

namespace ppcm::experiments {

void Progress::start(const std::string& label, long total) {
  std::lock_guard<std::mutex> lock(mutex_);
  label_ = label;
  total_ = total;
  done_ = 0;
  start_ = last_print_ = std::chrono::steady_clock::now();
  printed_ = false;
}

void Progress::tick(long steps) {
  done_ += steps;
  if (!out_) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (elapsed < quiet_s_) return;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  const double every_s = terminal_ ? 1.0 : 10.0;
  if (!lock.owns_lock() || std::chrono::duration<double>(now - last_print_).count() < every_s) return;
  last_print_ = now;
  print_locked(false);
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (out_ && printed_ && terminal_) print_locked(true);
  printed_ = false;
}

void Progress::print_locked(bool final_line) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const long done = done_;
  char buf[160];
  if (total_ > 0 && done > 0 && done < total_)
    std::snprintf(buf, sizeof buf, "%ld / %ld, %.0f s, about %.0f s left", done, total_, elapsed,
                  elapsed * (total_ - done) / done);
  else if (total_ > 0)
    std::snprintf(buf, sizeof buf, "%ld / %ld, %.0f s", done, total_, elapsed);
  else
    std::snprintf(buf, sizeof buf, "%ld, %.0f s", done, elapsed);
  if (terminal_)
    *out_ << "\r[" << label_ << "] " << buf << "    " << (final_line ? "\n" : "") << std::flush;
  else
    *out_ << "[" << label_ << "] " << buf << "\n" << std::flush;
  printed_ = true;
}

}  // namespace ppcm::experiments
