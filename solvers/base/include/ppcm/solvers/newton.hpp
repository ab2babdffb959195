// The closed-form Newton iteration (paper eq. 9) with the safeguards a real
// solver needs: a minimum-norm step where the Newton matrix is singular
// (the straight configuration, docs/model.md §14), an optional step-length cap and
// a backtracking line search on the merit 1/2 |r|^2.
//
// The iteration does not know how the linear system is solved: a
// NewtonSystem does (dense LU, or the limb-by-limb elimination).
#pragma once

#include <string>

#include <Eigen/Core>

#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct NewtonOptions {
  int max_iterations = 100;
  double residual_tolerance = 1e-10;  // on |r|_inf (N, N m, m, rad mixed: all O(1) here)
  double singular_rcond = 1e-12;      // reciprocal condition below which the step is minimum-norm
  double armijo = 1e-4;               // sufficient decrease of the merit
  double backtrack = 0.5;             // line-search reduction factor
  double min_step_fraction = 1e-6;    // below this fraction the line search gives up
  double max_step = 0.0;              // cap on |dx|_inf per iteration, 0 = none
  Deadline deadline;                  // checked before every iteration

  // False, with a reason naming the option, when the options cannot be used.
  bool validate(std::string* why) const;
};

struct NewtonStep {
  bool minimum_norm = false;
  double predicted_merit = 0.0;  // 1/2 |r + J dx|^2 (0 for an exact solve)
};

class NewtonSystem {
 public:
  virtual ~NewtonSystem() = default;
  virtual int num_unknowns() const = 0;
  // Residual at x; false where it cannot be evaluated.
  virtual bool residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) = 0;
  // The Newton step at x (r = residual(x)); false on a failed linear solve.
  virtual bool step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) = 0;
};

// The iteration's vectors (residual, step, trial point and its residual),
// kept by a caller that solves repeatedly, as a backend does: a solve then
// allocates none of them (they were 4 of a warm solve's 9 allocations).
struct NewtonBuffers {
  Eigen::VectorXd r, dx, xt, rt;
};

// Iterates from *x. On kConverged, *x is the solution; otherwise *x is the
// last iterate, which is not an answer. buffers: null for vectors of its
// own; otherwise none of them may be *x itself.
SolveReport newton_solve(NewtonSystem& system, const NewtonOptions& options, Eigen::VectorXd* x,
                         NewtonBuffers* buffers = nullptr);

}  // namespace ppcm
