// A backend for the forward equilibrium: anything that takes the one
// ForwardEquilibrium (or its energy form) and returns a state in the forward
// layout with a SolveReport. Backends print nothing and keep their library's
// headers out of this one.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct ForwardBackendOptions {
  int max_iterations = 100;
  // Every backend is judged on the same forward residual, |r|_inf.
  double residual_tolerance = 1e-10;

  // False, with a reason naming the option, when they cannot be used.
  bool validate(std::string* why) const;
};

class ForwardBackend {
 public:
  virtual ~ForwardBackend() = default;
  virtual std::string name() const = 0;
  // Solves from *x (forward layout). On kConverged *x is an equilibrium whose
  // forward residual is below the tolerance; otherwise *x is no answer.
  virtual SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) = 0;
};

// The backends by the names `ppcm forward --solver` takes. Throws
// std::invalid_argument naming an unknown name.
std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name,
                                                     const ForwardBackendOptions& options = {});
std::vector<std::string> forward_backend_names();

}  // namespace ppcm
