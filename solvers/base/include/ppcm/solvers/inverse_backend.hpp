// A backend for the redundant inverse problem: it takes the one
// InverseEquilibrium (constraints) and an InverseObjective (cost) and returns
// the inverse unknowns y = (u, theta, F) with a SolveReport. Like the forward
// backends, it prints nothing and keeps its library's headers to itself.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/problems/inverse_program.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct InverseBackendOptions {
  int max_iterations = 500;
  double constraint_tolerance = 1e-9;  // on the forward residual at the asked pose, |r|_inf
  // For continuation: stop as soon as the constraints hold (the objective
  // then only chooses the direction of the steps). Honoured by every backend.
  bool stop_when_feasible = false;

  // Stop there (kTimeLimit); none by default.
  Deadline deadline;

  // False, with a reason naming the option, when they cannot be used.
  bool validate(std::string* why) const;
};

class InverseBackend {
 public:
  explicit InverseBackend(const InverseBackendOptions& options) : options_(options) {}
  virtual ~InverseBackend() = default;
  virtual std::string name() const = 0;
  // The forms it needs of an objective (ObjectiveForm flags; e.g. the
  // Gauss-Newton one needs an input distance, Ceres a least-squares form).
  virtual ObjectiveForms required_forms() const { return kValueAndGradient; }
  bool supports(const InverseObjective& objective) const {
    return (objective.forms() & required_forms()) == required_forms();
  }
  // From a start *y (ideally feasible). On kConverged *y is feasible to the
  // tolerance, within the input limits, and optimal by the backend's test.
  // Opens the solve (names the solver, starts the clock, refuses invalid
  // options, a start of the wrong size or not finite, and an objective
  // without the forms the backend needs), then runs the backend.
  SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y);
  const InverseBackendOptions& options() const { return options_; }

 protected:
  // The backend's own work, after the opening; it ends through `guard`.
  virtual SolveReport run(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y,
                          SolveGuard& guard) = 0;
  InverseBackendOptions options_;
};

// How a backend's run ended, in its own terms: its final point, whether its
// library ended by its own convergence test, and if not, what status that
// stands for.
struct InverseRunEnd {
  bool has_point = false;
  Eigen::VectorXd point;
  bool own_test_passed = false;
  SolveStatus failure = SolveStatus::kNoProgress;
  std::string how;                // e.g. "Ipopt ended with Solve_Succeeded after 12 iterations"
  bool stopped_feasible = false;  // stop_when_feasible ended the run
};

// The one verdict every inverse backend's result goes through:
//  - stopped when feasible with a best feasible point: that point, converged;
//  - the library's own test passed and program.judge(point) passed: the
//    point, converged, with the verdict's numbers;
//  - otherwise the failure (kNoProgress where the library succeeded at a
//    point the verdict refuses), with what failed, and *y the best feasible
//    point within the limits met, else the final point, else the start.
// report.residual_inf is |r|_inf at the returned *y.
SolveReport finish_inverse_solve(InverseProgram& program, const InverseRunEnd& end, SolveGuard& guard,
                                 Eigen::VectorXd* y);

}  // namespace ppcm
