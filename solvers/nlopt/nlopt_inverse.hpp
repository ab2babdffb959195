// `nlopt` and `nlopt-global` for the redundant inverse problem
// (InverseEquilibrium, MODEL.md §5): every inverse unknown y = (u, theta, F)
// at once, with the objective's exact gradient, the forward residual at the
// pose as equality constraints (one mconstraint with the dense Jacobian of
// InverseEquilibrium::evaluate) and the actuator limits as bounds on u.
//
//   nlopt         NLOPT_LD_SLSQP from the incoming y (feasible or not).
//                 Every objective.
//   nlopt-global  multistart over the 3-dimensional redundancy, for
//                 objectives with several local optima (the stiffness ones
//                 above all: measured, a target stiffness has dozens of
//                 local minima at one pose, basins ~0.2 wide in the metric
//                 of `nearest`). SLSQP from the incoming y; then seeds:
//                 feasible points reached by the Gauss-Newton `newton`
//                 inverse backend walking along the solution set from the
//                 incoming point towards deterministic (Halton) samples of
//                 the inputs across the limits; the seeds that are stable
//                 and within the limits, by increasing objective, each
//                 polished by SLSQP unless a better seed lies within
//                 cluster_radius (MLSL's rule); the best converged, stable
//                 optimum wins. Every objective.
//
// Why multistart and not NLopt's own global methods: the feasible set is a
// 3-dimensional manifold in 3n + 15 unknowns; MLSL accepts only bounds, and
// GN_ISRES's penalty handling cannot stay on 3n + 12 nonlinear equalities.
// Sampling the inputs and walking onto the manifold with the problem's own
// Gauss-Newton keeps every start feasible.
//
// Scaling. NLopt works on z = y ./ s: q in units of the mean strip length l
// (the metric of `nearest`), psi in rad, each passive joint in 1/sqrt(k)
// (the elastic energy is 1/2 |z_theta|^2, as in the forward `nlopt`), the
// tip forces in 2 sqrt(k)/L and moments in sqrt(k) (k of a revolute joint):
// a unit step in any of them changes the joint torques alike (arms ~ L/2).
// Against forces in EI/L^2 and moments in EI/L it halves the evaluations
// on `nearest` and `min-energy` (measured at 3 poses: 211 -> 111 at n = 20,
// 229 -> 102 at n = 80); cond(J diag(s)) is ~1e3 at n = 20 and 80. The constraints stay in their
// units (m, rad, N, N m), with NLopt's feasibility tolerance equal to
// constraint_tolerance on every row, so NLopt's "feasible" is ours.
//
// Convergence of `nlopt` (kConverged exactly when all hold at the returned y):
//  - feasible: |r|_inf <= constraint_tolerance (if SLSQP's last point misses
//    it by a little, up to 3 minimum-norm Gauss-Newton projections onto
//    r = 0 are taken; they move y by O(|r|));
//  - within the bounds on u;
//  - SLSQP ended by one of its own tests: XTOL_REACHED (steps below
//    kNloptInverseStepTolerance in every z), FTOL_REACHED, SUCCESS, or
//    ROUNDOFF_LIMITED (its line search finds no descent);
//  - first-order optimality, checked by the backend itself: the gradient in
//    z, less its least-squares part in the span of the constraint gradients
//    and of the active bounds (the projected gradient), is at most
//    kNloptInverseStationarityTolerance times the larger of |grad_z f|_inf
//    there and at the start, plus 1e-12 (rounding noise where f attains 0);
//    and the active bounds' multipliers have the sign of a minimum. Measured
//    at converged points (n = 20): 1e-14..1e-10 relative from the tracked
//    starts on `nearest` and `min-energy`, up to 1e-7 on the stiffness
//    objectives and 2e-6 from some of nlopt-global's seeds; SLSQP's floor
//    on `max-stiffness` at n = 80 is 1e-6..3e-5 (confirmed by differences
//    along the solution set), so some of those runs end kNoProgress.
// SLSQP also ends on XTOL_REACHED short of stationarity, when its line
// search shrinks the steps to nothing (seen on the stiffness objectives):
// it is then restarted from its last point (a fresh quasi-Newton Hessian),
// up to 3 times within the evaluation budget.
// Otherwise: MAXEVAL_REACHED -> kIterationLimit; a final point that is not
// feasible or not stationary -> kNoProgress; FAILURE, INVALID_ARGS,
// OUT_OF_MEMORY, an objective that cannot be evaluated at the start ->
// kNumericalFailure. Not converged, *y is the best feasible point within the
// bounds met (lowest objective; the start if it was one), else SLSQP's last.
//
// options.max_iterations bounds the objective evaluations of a solve, its
// restarts included (one per SQP iteration plus line-search trials;
// nlopt-global: of each of its local runs). iterations in the report =
// objective evaluations; history = one record per evaluation (|r|_inf,
// |dy|_inf from the previous one; none where the objective could not be
// evaluated, as SLSQP then asks for no constraints). stop_when_feasible:
// the first evaluated point feasible within the bounds ends the run,
// converged.
#pragma once

#include <memory>

#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

inline constexpr double kNloptInverseStepTolerance = 1e-10;       // |dz| per variable
inline constexpr double kNloptInverseStationarityTolerance = 1e-5;  // relative projected gradient

// Defaults: on 24 attainable target stiffnesses (K of random stable loaded
// equilibria, default model, n = 20, cold start through solve_inverse) 22
// are found (K to 1e-12; the other two end at 2 % and 3 %), in 0.85..2.7 s
// each; `nlopt` alone finds 3 (10..93 ms). `nearest` and `min-energy` take
// 1.5..1.8 s, `max-stiffness` 4.4..6 s.
struct NloptGlobalOptions {
  // Sampled inputs; each costs one Gauss-Newton walk (~3 ms at n = 20).
  int samples = 200;
  // Gauss-Newton iterations of a walk: a seed need not be the point
  // nearest to its sample (30 against 500: seeds as good, 3x faster).
  int walk_iterations = 30;
  // A seed is not polished when a better seed lies within this distance
  // (metric of `nearest`: q in l, psi in rad); measured basins are ~0.2.
  double cluster_radius = 0.15;
  // At most this many SLSQP runs from seeds (~5..50 ms each at n = 20).
  // Fewer lose optima: on `nearest` and `min-energy` at 3 poses, 100 runs
  // end above what 200 find in 3 of 6 cases.
  int max_local_runs = 200;
  // Offset into the Halton sequence: another seed, another deterministic
  // set of samples.
  unsigned seed = 0;
};

std::unique_ptr<InverseBackend> make_nlopt_inverse_backend(const InverseBackendOptions& options);
std::unique_ptr<InverseBackend> make_nlopt_global_inverse_backend(const InverseBackendOptions& options,
                                                                   const NloptGlobalOptions& global = {});

}  // namespace ppcm
