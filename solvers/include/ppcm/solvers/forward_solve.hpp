// Getting an equilibrium for given inputs and load, with any backend:
// from a guessed pose, or, without a guess, by continuation from the
// straight configuration (MODEL.md §7: large input or load changes need it).
// The equilibrium returned is analysed (stiffness, stability, mode).
#pragma once

#include <optional>
#include <string>

#include <Eigen/Core>

#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

struct ForwardSolveOptions {
  std::string solver = "newton";
  ForwardBackendOptions backend;
  std::optional<Pose> guess_pose;   // start there instead of continuing from home
  double initial_step = 0.1;        // continuation step in the path parameter [0, 1]
  double max_step = 0.1;            // larger steps can jump to another branch
  double min_step = 1.0 / 4096;     // give up below this step
  int max_steps = 400;
  bool require_stable = true;       // an unstable equilibrium is reported as kUnstable

  bool validate(std::string* why) const;
};

struct ForwardResult {
  SolveReport report;            // the final solve (continuation totals in iterations/time)
  Eigen::VectorXd state;         // forward layout; meaningful only if report.converged()
  EquilibriumAnalysis analysis;  // of state, when converged
  int continuation_steps = 0;
};

// Throws std::invalid_argument for an unknown solver or invalid options.
ForwardResult solve_forward(const Model& model, const Inputs& inputs, const Wrench& load,
                            const ForwardSolveOptions& options);

// A start state for a guessed pose: each strip with the linear curvature of
// beam theory that meets its clamp's tangent and lateral offset; no wrenches.
Eigen::VectorXd guess_state(const ForwardEquilibrium& problem, const Pose& pose);

// The analysis of a forward state, through the energy form.
EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x);

}  // namespace ppcm
