// The hard stop behind --time-limit S. The solvers stop themselves at their
// deadline (commands.hpp: 90 % of S), but a step that cannot be interrupted
// (the dense O(n^3) analysis of a large model, one long factorisation) can
// outlast S. If the command has not begun its answer by S, this clock's
// thread writes the time-limit answer, without a point, and ends the
// process with exit status 1.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

namespace ppcm::cli {

class AnswerClock {
 public:
  AnswerClock() = default;  // unarmed until arm()
  AnswerClock(const AnswerClock&) = delete;
  AnswerClock& operator=(const AnswerClock&) = delete;
  ~AnswerClock() {
    claim();
    if (thread_.joinable()) thread_.join();
  }

  // Starts the clock: S seconds from now (S <= 0: no clock).
  void arm(double limit_s, bool json) {
    if (!(limit_s > 0)) return;
    thread_ = std::thread([this, limit_s, json] {
      std::unique_lock<std::mutex> lock(mutex_);
      if (answered_.wait_for(lock, std::chrono::duration<double>(limit_s), [this] { return claimed_; })) return;
      std::ostringstream message;
      message << "the time limit of " << limit_s << " s ran out before an answer was ready";
      if (json)
        std::cout << nlohmann::json{{"status", "time_limit"}, {"message", message.str()}}.dump() << "\n";
      else
        std::cout << "status      time_limit: " << message.str() << "\n";
      std::cout.flush();
      std::_Exit(1);  // with the lock held: the answer, if any, is never written
    });
  }

  // Called before the command writes anything (answer or error): from then
  // on the clock cannot fire. If it has fired, this blocks while the
  // process ends.
  void claim() {
    std::lock_guard<std::mutex> lock(mutex_);
    claimed_ = true;
    answered_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable answered_;
  bool claimed_ = false;
  std::thread thread_;
};

}  // namespace ppcm::cli
