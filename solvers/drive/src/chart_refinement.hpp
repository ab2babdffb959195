// Refining an inverse objective on the wrench chart's solution set: the
// global search polishes its candidates with it, tracking re-solves with it
// along a path of poses (solvers/drive only).
#pragma once

#include "chart_walker.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/inverse_objectives.hpp"

namespace ppcm::drive_detail {

// The objective at a point of the chart: from the chart's compliance where
// the objective is a function of it, else from the inverse unknowns y.
bool value_at(const InverseEquilibrium& problem, const InverseObjective& objective, const WrenchChart& chart,
              const ChartPoint& point, const Eigen::VectorXd& y, double* f);

// Levenberg-Marquardt on the objective's least-squares form 1/2 |r|^2 over
// the solution set, in coordinates of its tangent space (scaled wrenches),
// with the exact Jacobian dr/dy dy/dz; every trial projected back onto the
// rails and kept within the input limits. z must be near the rails (it is
// projected first). Returns 1/2 |r|^2 at the final z (infinity if it
// cannot be evaluated) and leaves the walker's point there. *stationary (if
// not null): whether it ended at a stationary point of the set, |J^T r|_inf
// <= 1e-8 |J|_inf |r|_inf (or r = 0), not at its iteration limit or on a
// bound.
double refine_in_chart(const InverseEquilibrium& problem, const InverseObjective& objective, ChartWalker& walker,
                       int max_iterations, ChartWrenches* z, bool* stationary = nullptr);

// Newton's method on the objective over the solution set, in the same
// tangent coordinates: its exact gradient (df/dy dy/dz); its Hessian by
// differences of that gradient along the tangent basis, each carried back
// by projection onto the tangent space at z; lifted to positive definite and
// damped until a trial within the limits descends. Inputs at a limit are
// held as in refine_in_chart and moved onto it; there the step is that of
// the Lagrangian (the limit's own curvature differenced the same way), and
// a saddle on a face is left along its negative curvature. Where the
// refinement's Gauss-Newton converges linearly (residuals that do not vanish
// at the optimum: max-stiffness), this converges quadratically, and its test
// says whether the end is a minimum. Any objective (only its value and
// gradient are used). Returns f at the final z (infinity if it cannot be
// evaluated) and leaves the walker's point there. *stationary: it ended at a
// local minimum on the set within the limits: in the directions the limits
// leave free, a positive definite Hessian (least eigenvalue above 1e-6 of
// the largest) whose Newton step predicts a decrease below 1e-12 of |f|;
// every held input within 1e-11 (input metric) of its limit, with a
// multiplier of the right sign above 1e-6 of the largest.
double newton_in_chart(const InverseEquilibrium& problem, const InverseObjective& objective, ChartWalker& walker,
                       int max_iterations, ChartWrenches* z, bool* stationary = nullptr);

}  // namespace ppcm::drive_detail
