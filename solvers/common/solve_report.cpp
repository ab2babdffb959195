#include "ppcm/solvers/solve_report.hpp"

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
  }
  return "unknown";
}

}  // namespace ppcm
