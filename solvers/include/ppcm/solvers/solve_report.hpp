// What every backend says about a solve (after Ceres' Summary): how it ended,
// why, and how it got there. A report whose status is not kConverged comes
// with no answer: callers must not use the state it leaves behind as one.
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace ppcm {

enum class SolveStatus {
  kConverged,
  kIterationLimit,     // ran out of iterations
  kNoProgress,         // the line search / trust region could not reduce the residual
  kNumericalFailure,   // non-finite values, a failed factorisation, a backend error
  kInfeasible,         // the backend proved or reported the constraints infeasible
  kInvalidOptions,     // the options were refused before solving
  kUnstable,           // converged to an equilibrium that is not stable
};

const char* to_string(SolveStatus s);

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

  bool converged() const { return status == SolveStatus::kConverged; }
};

// How every backend ends a solve: finish(status, message) sets both, the
// time since `start`, and returns the report.
class ReportCloser {
 public:
  ReportCloser(SolveReport& report, std::chrono::steady_clock::time_point start) : report_(report), start_(start) {}
  SolveReport operator()(SolveStatus status, std::string message) const {
    report_.status = status;
    report_.message = std::move(message);
    report_.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return report_;
  }

 private:
  SolveReport& report_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace ppcm
