// The energy globalisation of the Newton backends (docs/model.md §6, §7): a
// stable equilibrium is a strict local minimum of the potential energy V on
// the closure manifold, so where Newton on r stalls (|r|^2 has local minima
// that are no equilibria) or ends at a saddle, V is minimised directly:
//   - feasible path: every iterate is on c = 0 (minimum-norm Gauss-Newton
//     restoration of the closure after each step, in the metric of the
//     joint stiffnesses: an axial joint, EA/l, is sqrt(EA/EI) times as
//     costly to move as a bending one, so a correction bends rather than
//     stretches);
//   - the step is Newton's on the reduced energy, Z^T grad V with the
//     reduced Lagrangian Hessian Z^T H Z (Z an orthonormal basis of the
//     closure's null space, multipliers by least squares), its eigenvalues
//     replaced by their absolute values (floored), so that it descends and
//     leaves saddles along their negative curvature;
//   - a trust region on the step (max-norm in rad and m), grown after good
//     steps and shrunk after rejected ones; a step is kept only when V
//     decreases;
//   - at a saddle (reduced gradient ~ 0, negative curvature) the first step
//     follows the critical mode, both ways tried.
// It ends near a minimum (reduced gradient small and reduced Hessian
// positive definite), where Newton on r converges quadratically. Each step
// is O(n) through the reduced Hessian's KKT system
// (reduced_energy_hessian.hpp), with a shift instead of the mirrored
// eigenvalues where the curvature is below the floor. Where that structure
// does not apply (a closure of rank below 2, 3 passive joints or fewer,
// nearly parallel nearly straight strips, a pivot that stays round-off or
// a lowest mode not found) the step is the dense one, an
// eigendecomposition (O(n^3)), up to 1000 unknowns; beyond, nearly
// parallel strips are taken as straight all the same, and otherwise the
// descent stops there and says so. The reduced gradient is grad - A^T lambda
// with the multipliers by least squares in the restoration's metric, in
// both: its weighted max-norm, unlike that of Z^T grad, does not depend on
// the basis (without axial joints the metric is the Euclidean one, and
// this is Z Z^T grad). It runs only when plain Newton fails or ends at a
// saddle.
#pragma once

#include <string>

#include <Eigen/Core>

#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct EnergyDescentOutcome {
  bool reached_minimum = false;  // reduced gradient below tolerance, reduced Hessian positive definite
  int iterations = 0;
  // Iterations (the final check included) that took the dense step: where
  // the structured one does not apply (see energy_descent.cpp).
  int dense_steps = 0;
  double energy = 0.0;
  std::string message;
};

// From the forward state *x (its joints and pose; the wrenches are
// recomputed); leaves in *x the end point in the forward layout, with the
// least-squares tip wrenches.
// It stops early, where it got to, once `deadline` has passed. method
// kDense takes the dense step throughout (the tests' reference).
EnergyDescentOutcome energy_descent(const ForwardEquilibrium& problem, Eigen::VectorXd* x, int max_iterations,
                                    const Deadline& deadline = {},
                                    AnalysisMethod method = AnalysisMethod::kAutomatic);

}  // namespace ppcm
