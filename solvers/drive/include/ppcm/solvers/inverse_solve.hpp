// Getting the inputs for a pose: a feasible start by tracking the pose from
// the equilibrium at the start inputs (Gauss-Newton `nearest`, continuation
// in the pose), then the chosen backend on the chosen objective, then the
// round trip: the inputs found, solved forward, must give the asked pose,
// within the limits, stably.
#pragma once

#include <optional>
#include <string>

#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

struct InverseSolveOptions {
  std::string solver;                 // empty: `ipopt` (`newton` is the fast choice for tracking with nearest)
  InverseBackendOptions backend;
  std::optional<Inputs> start_inputs; // default: the straight configuration's inputs
  double pose_tolerance = 1e-8;       // round trip: |achieved - asked|_inf [m, rad]
};

struct InverseResult {
  SolveReport report;              // converged only if every check passed
  bool has_point = false;          // a best point exists (also when the request is not met)
  Inputs inputs = Inputs::Zero();
  Eigen::VectorXd y;               // inverse unknowns at the point
  double objective_value = 0.0;
  ForwardResult equilibrium;       // the forward solve at `inputs` (round trip)
  Pose pose_error = Pose::Zero();  // achieved minus asked
  int tracking_steps = 0;
};

// Throws std::invalid_argument for an unknown solver, or one that does not
// support the objective.
InverseResult solve_inverse(const Model& model, const Pose& pose, const Wrench& load,
                            const InverseObjective& objective, const InverseSolveOptions& options);

}  // namespace ppcm
