// Getting an equilibrium for given inputs and load, with any backend:
// from a guessed pose, or, without a guess, by continuation from the
// straight configuration (docs/model.md §14: large input or load changes need it).
// The equilibrium returned is analysed (stiffness, stability, mode).
#pragma once

#include <optional>
#include <string>

#include <Eigen/Core>

#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/equilibrium_shape.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/start_guess.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {

struct ForwardSolveOptions {
  std::string solver = "newton";
  std::optional<ForwardBackendOptions> backend;  // empty: the registry's defaults for `solver`
  std::optional<Pose> guess_pose;   // start there instead of continuing from home
  // Restart exactly from this state (forward layout), e.g. one written by
  // `ppcm forward --json` and read back (--guess FILE); no continuation.
  std::optional<Eigen::VectorXd> guess_state;
  double initial_step = 0.1;        // continuation step in the path parameter [0, 1]
  double max_step = 0.1;            // larger steps can jump to another branch
  double min_step = 1.0 / 4096;     // give up below this step
  int max_steps = 400;
  bool require_stable = true;       // an unstable equilibrium is reported as kUnstable
  // No solve starts after it, and the backends stop at it (kTimeLimit, no
  // equilibrium). The analysis of an equilibrium found (dense, O(n^3)) is
  // not interrupted. None by default.
  Deadline deadline;

  bool validate(std::string* why) const;
};

struct ForwardResult {
  SolveReport report;            // the final solve (continuation totals in iterations/time)
  Inputs inputs = Inputs::Zero();
  Wrench load = Wrench::Zero();
  Eigen::VectorXd state;         // forward layout; meaningful only if has_equilibrium()
  EquilibriumAnalysis analysis;  // of state, when it is an equilibrium
  std::optional<EquilibriumShape> shape;  // pose, tip wrenches, strip shapes, bending, energy
  int continuation_steps = 0;

  // An equilibrium was found: converged, or converged to an unstable one.
  bool has_equilibrium() const { return shape.has_value(); }
};

// Throws std::invalid_argument for an unknown solver or invalid options.
ForwardResult solve_forward(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs, const Wrench& load,
                            const ForwardSolveOptions& options);
ForwardResult solve_forward(const Model& model, const Inputs& inputs, const Wrench& load,
                            const ForwardSolveOptions& options);

// Analyses and describes an equilibrium state x of `problem` (converged by
// `report`): fills analysis and shape, and turns the status into kUnstable
// (with the margin in the message) when require_stable and it is not stable.
// `analysis`, if given, is x's own, already computed: not computed again.
ForwardResult equilibrium_result(const ForwardEquilibrium& problem, const Eigen::VectorXd& x, SolveReport report,
                                 bool require_stable, const EquilibriumAnalysis* analysis = nullptr);

}  // namespace ppcm
