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
#include "ppcm/solvers/deflation.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct ForwardBackendOptions {
  int max_iterations = 100;
  // Every backend is judged on the same forward residual, |r|_inf.
  double residual_tolerance = 1e-10;
  // Ask for a stable equilibrium: a backend that can (the Newton ones)
  // checks the end point's stability, and where Newton on r stalls or ends
  // at a saddle it descends the potential energy and converges again from
  // there. Off for the steps of a continuation, which must follow a branch
  // whatever its stability; report.saddle says where it ended at a saddle.
  bool seek_stable = false;

  // Stop there (kTimeLimit); none by default.
  Deadline deadline;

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
  // The same with the roots in `deflation` removed (deflation.hpp), for the
  // search of every equilibrium. Backends that cannot deflate say so
  // (kInvalidOptions) and leave *x as it is.
  virtual bool supports_deflation() const { return false; }
  virtual SolveReport solve_deflated(const ForwardEquilibrium& problem, const Deflation& deflation,
                                     Eigen::VectorXd* x);
};

}  // namespace ppcm
