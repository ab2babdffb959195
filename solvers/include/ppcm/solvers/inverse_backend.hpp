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
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct InverseBackendOptions {
  int max_iterations = 500;
  double constraint_tolerance = 1e-9;  // on the forward residual at the asked pose, |r|_inf
  // For continuation: stop as soon as the constraints hold (the objective
  // then only chooses the direction of the steps). Honoured by `newton`.
  bool stop_when_feasible = false;

  // False, with a reason naming the option, when they cannot be used.
  bool validate(std::string* why) const;
};

class InverseBackend {
 public:
  virtual ~InverseBackend() = default;
  virtual std::string name() const = 0;
  // Whether this backend can optimise this objective (e.g. the Gauss-Newton
  // one only solves `nearest`).
  virtual bool supports(const InverseObjective& objective) const = 0;
  // From a start *y (ideally feasible). On kConverged *y is feasible to the
  // tolerance, within the input limits, and optimal by the backend's test.
  virtual SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective,
                            Eigen::VectorXd* y) = 0;
};

// Throws std::invalid_argument naming an unknown backend.
std::unique_ptr<InverseBackend> make_inverse_backend(const std::string& name, const InverseBackendOptions& options = {});
std::vector<std::string> inverse_backend_names();

}  // namespace ppcm
