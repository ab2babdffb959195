// What every backend says about a solve (after Ceres' Summary): how it ended,
// why, and how it got there. A report whose status is not kConverged comes
// with no answer: callers must not use the state it leaves behind as one.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace ppcm {

enum class SolveStatus {
  kConverged,
  kIterationLimit,     // ran out of iterations
  kNoProgress,         // the line search / trust region could not reduce the residual
  kNumericalFailure,   // non-finite values, a failed factorisation, a backend error
  kInfeasible,         // the backend proved or reported the constraints infeasible
  kInvalidOptions,     // the options were refused before solving
  kUnstable,           // converged to an equilibrium that is not stable
  kTimeLimit,          // the request's deadline passed before an answer
};

const char* to_string(SolveStatus s);

// The wall-clock deadline of one request (a --time-limit), shared by every
// solve it makes: backends stop at it, the drivers start nothing after it.
// Absolute rather than a duration, so that it holds across many solves.
// Default: none.
struct Deadline {
  using Clock = std::chrono::steady_clock;
  Clock::time_point at = Clock::time_point::max();

  // `seconds` from now; 0 (or +inf) is none.
  static Deadline in(double seconds);
  bool none() const { return at == Clock::time_point::max(); }
  bool passed() const { return !none() && Clock::now() >= at; }
  double remaining_s() const;  // +inf when none, 0 once passed
};

struct IterationRecord {
  int iteration = 0;
  double residual_inf = 0.0;  // after this iteration
  double step_inf = 0.0;      // size of the accepted step
  double step_fraction = 1.0; // line-search fraction of the full step
  bool minimum_norm = false;  // the linear system was singular: a minimum-norm step was taken
};

struct SolveReport {
  SolveStatus status = SolveStatus::kNumericalFailure;
  std::string solver;
  std::string message;
  int iterations = 0;
  double residual_inf = 0.0;
  double time_s = 0.0;
  std::vector<IterationRecord> history;
  // Converged to an equilibrium that is not stable (only backends that check
  // stability, see ForwardBackendOptions::seek_stable, set it).
  bool saddle = false;

  bool converged() const { return status == SolveStatus::kConverged; }
};

// Opens and closes every solve of every backend (and strategy): names the
// solver and starts the clock when constructed; open() refuses, with the
// report already closed, options that do not validate (kInvalidOptions), a
// start of the wrong size (kInvalidOptions) and a start that is not finite
// (kNumericalFailure); finish(status, message) sets both and the time since
// construction, and returns the report. A solve that ends unconverged after
// the deadline of its options (open) ends kTimeLimit, whatever its own
// reason: running out of time is why it did not finish.
class SolveGuard {
 public:
  explicit SolveGuard(std::string solver) : start_(std::chrono::steady_clock::now()) {
    report_.solver = std::move(solver);
  }

  SolveReport& report() { return report_; }
  const SolveReport& report() const { return report_; }

  // Options: anything with bool validate(std::string* why) const.
  template <typename Options>
  bool open(const Options& options, const Eigen::VectorXd& start, Eigen::Index expected_size) {
    std::string why;
    if (!options.validate(&why)) {
      finish(SolveStatus::kInvalidOptions, why);
      return false;
    }
    deadline_ = options.deadline;
    return open_start(start, expected_size);
  }
  bool open_start(const Eigen::VectorXd& start, Eigen::Index expected_size);

  SolveReport finish(SolveStatus status, std::string message);
  SolveReport operator()(SolveStatus status, std::string message) { return finish(status, std::move(message)); }
  // As finish, moving the report out (its history and message not copied):
  // for the last use of the guard, whose report() is not to be read after
  // it (moved from).
  SolveReport release(SolveStatus status, std::string message);
  double elapsed_s() const;

 private:
  void close(SolveStatus status, std::string message);

  SolveReport report_;
  std::chrono::steady_clock::time_point start_;
  Deadline deadline_;
};

}  // namespace ppcm
