#include "ppcm/solvers/solve_report.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace ppcm {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged: return "converged";
    case SolveStatus::kIterationLimit: return "iteration_limit";
    case SolveStatus::kNoProgress: return "no_progress";
    case SolveStatus::kNumericalFailure: return "numerical_failure";
    case SolveStatus::kInfeasible: return "infeasible";
    case SolveStatus::kInvalidOptions: return "invalid_options";
    case SolveStatus::kUnstable: return "unstable";
    case SolveStatus::kTimeLimit: return "time_limit";
  }
  return "unknown";
}

Deadline Deadline::in(double seconds) {
  Deadline d;
  if (seconds > 0 && std::isfinite(seconds))
    d.at = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  return d;
}

double Deadline::remaining_s() const {
  if (none()) return HUGE_VAL;
  return std::max(0.0, std::chrono::duration<double>(at - Clock::now()).count());
}

bool SolveGuard::open_start(const Eigen::VectorXd& start, Eigen::Index expected_size) {
  if (start.size() != expected_size) {
    std::ostringstream os;
    os << "the start has " << start.size() << " unknowns, the problem " << expected_size;
    finish(SolveStatus::kInvalidOptions, os.str());
    return false;
  }
  if (!start.allFinite()) {
    finish(SolveStatus::kNumericalFailure, "the start is not finite");
    return false;
  }
  return true;
}

double SolveGuard::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void SolveGuard::close(SolveStatus status, std::string message) {
  if (status != SolveStatus::kConverged && status != SolveStatus::kInvalidOptions && deadline_.passed()) {
    status = SolveStatus::kTimeLimit;
    message = "the time limit ran out (" + message + ")";
  }
  report_.status = status;
  report_.message = std::move(message);
  report_.time_s = elapsed_s();
}

SolveReport SolveGuard::finish(SolveStatus status, std::string message) {
  close(status, std::move(message));
  return report_;
}

SolveReport SolveGuard::release(SolveStatus status, std::string message) {
  close(status, std::move(message));
  return std::move(report_);
}

}  // namespace ppcm
