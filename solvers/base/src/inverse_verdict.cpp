#include <sstream>

#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

SolveReport InverseBackend::solve(const InverseEquilibrium& problem, const InverseObjective& objective,
                                  Eigen::VectorXd* y) {
  SolveGuard guard(name());
  if (!guard.open(options_, *y, problem.layout().size())) return guard.report();
  if (!supports(objective))
    return guard.finish(SolveStatus::kInvalidOptions, "the backend '" + name() + "' cannot take the objective '" +
                                                          objective.name() + "' (it lacks a form the backend needs)");
  return run(problem, objective, y, guard);
}

SolveReport finish_inverse_solve(InverseProgram& program, const InverseRunEnd& end, SolveGuard& guard,
                                 Eigen::VectorXd* y) {
  SolveReport& rep = guard.report();
  std::ostringstream os;
  os << end.how;
  if (end.stopped_feasible && program.has_best()) {
    *y = program.best_y();
    rep.residual_inf = program.residual_inf(*y);
    return guard.finish(SolveStatus::kConverged, "feasible: " + os.str());
  }
  InverseVerdict verdict;
  if (end.has_point) verdict = program.judge(end.point);
  if (end.own_test_passed && verdict.passed()) {
    *y = end.point;
    rep.residual_inf = verdict.residual_inf;
    os << "; " << verdict.describe(program.tolerance());
    return guard.finish(SolveStatus::kConverged, os.str());
  }
  const SolveStatus status = end.own_test_passed ? SolveStatus::kNoProgress : end.failure;
  if (!end.has_point) os << "; no final point";
  else if (!verdict.passed()) os << "; at its final point " << verdict.describe(program.tolerance());
  if (program.failed_cost_evaluations() > 0)
    os << "; the objective failed at " << program.failed_cost_evaluations() << " trial point(s)";
  if (program.has_best()) {
    *y = program.best_y();
    os << "; returning the best feasible point met (objective " << program.best_value() << ")";
  } else if (end.has_point && end.point.size() == y->size()) {
    *y = end.point;
    os << "; no feasible point within the limits was met";
  } else {
    os << "; the start is returned";
  }
  rep.residual_inf = program.residual_inf(*y);
  return guard.finish(status, os.str());
}

}  // namespace ppcm
