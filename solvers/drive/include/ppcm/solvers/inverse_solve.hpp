// Getting the inputs for a pose. Locally: a feasible start by tracking the
// pose from the equilibrium at the start inputs (Gauss-Newton `nearest`,
// continuation in the pose), then the chosen backend on the chosen
// objective. Globally (the stiffness objectives by default): the best stable
// point of the sampled redundancy, polished by the chosen backend
// (global_search.hpp). Then the round trip: the inputs found, solved
// forward, must give the asked pose, within the limits, stably.
#pragma once

#include <optional>
#include <string>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/global_search.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

// How the objective's optimum is sought. kLocal: the backend from a feasible
// start (tracked from the start inputs). kGlobal: search_globally over the
// sampled redundancy with the backend as the polisher. kAuto: global for the
// stiffness objectives (many local optima), local for the others.
enum class InverseSearch { kAuto, kLocal, kGlobal };

struct InverseSolveOptions {
  std::string solver;                 // empty: default_inverse_backend(), ipopt if built, else newton
                                      // (`newton` is the fast choice for tracking with nearest)
  InverseBackendOptions backend;
  std::optional<Inputs> start_inputs; // default: the straight configuration's inputs
  double pose_tolerance = 1e-8;       // round trip: |achieved - asked|_inf [m, rad]
  InverseSearch search = InverseSearch::kAuto;
  GlobalSearchOptions global;
  // The request's deadline, for every stage and backend (their own
  // deadlines are replaced by it). When it passes: kTimeLimit, with the best
  // point so far (a stable sample of the global search, the backend's best
  // feasible point, or the feasible start) and no round trip. None by
  // default.
  Deadline deadline;
};

struct InverseResult {
  SolveReport report;              // converged only if every check passed
  bool has_point = false;          // a best point exists (also when the request is not met)
  Inputs inputs = Inputs::Zero();
  Eigen::VectorXd y;               // inverse unknowns at the point
  // The objective at the point; none without a point, or where it cannot be
  // evaluated there (e.g. a compliance that is not positive definite).
  std::optional<double> objective_value;
  ForwardResult equilibrium;       // the forward solve at `inputs` (round trip)
  Pose pose_error = Pose::Zero();  // achieved minus asked
  int tracking_steps = 0;
  // The global search, when it ran: samples, polishes, time.
  std::optional<GlobalSearchResult> global;
};

// The round trip of a point y of the inverse problem: the forward solve at
// its inputs, from its own state, by `backend` (newton), analysed.
ForwardResult round_trip(const InverseEquilibrium& problem, const Eigen::VectorXd& y, ForwardBackend& backend,
                         bool require_stable);

// Throws std::invalid_argument for an unknown solver, or one that does not
// support the objective.
InverseResult solve_inverse(const Model& model, const Pose& pose, const Wrench& load,
                            const InverseObjective& objective, const InverseSolveOptions& options);

}  // namespace ppcm
