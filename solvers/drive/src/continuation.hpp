// Private to solvers/drive: natural-parameter continuation of the forward
// equilibrium from the straight configuration to given inputs and load,
// shared by solve_forward and find_modes.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm::drive_detail {

struct ContinuationSteps {
  double initial_step = 0.1;  // in the path parameter [0, 1] of each leg
  double max_step = 0.1;
  double min_step = 1.0 / 4096;
  int max_steps = 400;
};

struct PathOutcome {
  SolveReport report;     // the last solve; converged when the inputs were reached
  Eigen::VectorXd state;  // the last equilibrium reached on the path (the answer only if converged)
  int steps = 0;
  int iterations = 0;
  // With axial compliance: the inextensible path reached the inputs, but
  // its end did not converge with the springs (not a stall of the path).
  bool polish_failed = false;
};

// Along the piecewise-linear input path start -> waypoints -> target's
// inputs, the load growing in proportion along the whole path. The first
// step starts from beam-theory shapes with a small bow of signs `bow` (the
// straight state is singular, docs/model.md §14); then secant predictors, the
// step grown by 1.5 after a success and halved after a failure.
// With axial compliance the path is followed with inextensible strips and
// its end solved with the axial springs: otherwise it follows straight,
// stretched strips under forces far past buckling, where the residual
// cannot fall below ~1e-9, and stalls. `state` is in the target's layout.
PathOutcome continue_from_straight(ForwardBackend& backend, const ForwardEquilibrium& target,
                                   const StraightConfiguration& start, const std::vector<Inputs>& waypoints,
                                   const std::array<int, 3>& bow, const ContinuationSteps& steps);

// The input paths tried in turn: straight to the inputs, revolute inputs
// first, prismatic first (a stall at a fold on one may be avoided on another).
std::vector<std::vector<Inputs>> continuation_paths(const StraightConfiguration& start, const Inputs& inputs);

}  // namespace ppcm::drive_detail
