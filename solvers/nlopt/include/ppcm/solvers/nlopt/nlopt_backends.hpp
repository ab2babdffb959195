// `nlopt` and `nlopt-auglag`: the forward equilibrium in its energy form
// (EnergyEquilibrium, docs/model.md §6) with NLopt: minimise the total potential V
// with its gradient subject to the 9 closure equalities (one mconstraint with
// its Jacobian), from the energy variables of the incoming state.
//
//   nlopt         NLOPT_LD_SLSQP (sequential quadratic programming, dense
//                 BFGS Hessian of the Lagrangian).
//   nlopt-auglag  NLOPT_AUGLAG with NLOPT_LD_TNEWTON_PRECOND_RESTART as the
//                 local optimiser: every constraint goes into the augmented
//                 Lagrangian (there are only equalities, so AUGLAG and
//                 AUGLAG_EQ coincide) and the subproblems are unconstrained.
//                 L-BFGS as the local optimiser stalls at |r|_inf 1e-8..1e-5
//                 on the stiff subproblems of a large penalty; the truncated
//                 Newton reaches 1e-11.
//
// NLopt returns no multipliers. At every objective evaluation the tip
// wrenches are recovered from stationarity, lambda = least-squares solution
// of A^T lambda = grad V (A the 9 x N closure Jacobian; complete orthogonal
// decomposition, minimum norm where A is rank-deficient as at the home
// configuration), the point is mapped to the forward layout (forward_state)
// and judged by the forward residual |r|_inf, like every backend.
//
// Convergence: kConverged exactly when an evaluated point has |r|_inf <= the
// tolerance; that point is the answer, and NLopt is stopped there
// (nlopt_force_stop). NLopt's own termination tests are only the fallback
// that ends a run short of the criterion, which is then reported by NLopt's
// code: XTOL/FTOL_REACHED, SUCCESS, STOPVAL_REACHED and ROUNDOFF_LIMITED ->
// kNoProgress; MAXEVAL/MAXTIME_REACHED -> kIterationLimit; FAILURE,
// INVALID_ARGS, OUT_OF_MEMORY -> kNumericalFailure; a trial point where the
// energy form is not finite -> kNumericalFailure. The message names the code.
// The evaluation budget is counted and enforced by the backend (AUGLAG's own
// maxeval is approximate: its subproblem overruns it, and a remaining
// budget of 0 means none to it); reaching it -> kIterationLimit.
// Where SLSQP stops on XTOL_REACHED or ROUNDOFF_LIMITED short of the
// criterion (its quasi-Newton Hessian gone stale), it is restarted from
// its best point with a fresh one, at most twice and while that improves
// the best |r|, within the same budget and deadline; the message counts
// the restarts. (The axial case of NloptReaches, test_nlopt_backend.cpp,
// ends at 1.3e-8 without: its reference state moved by 1e-12.)
//
// Scaling: NLopt sees the joints scaled by sqrt(k) (energy 1/2 |z|^2), so
// revolute and axial joints (EA/l is ~10^7 EI/l) look alike to the
// quasi-Newton start; the pose stays in m and rad, the energy in J. Fallback
// tests: a closure within tol/10 is feasible, steps changing no joint torque
// (k dtheta) nor pose coordinate by tol/10 end the run (xtol_abs per
// variable, xtol_rel off: the variables pass through 0); ftol is off, since
// at this accuracy energy changes are below the rounding of V.
//
// Report: iterations = objective evaluations (each with its constraints and
// gradients; for nlopt-auglag this includes the inner truncated-Newton
// evaluations, which use gradient differences). history = one record per
// objective evaluation: |r|_inf there, step_inf = |dx|_inf from the previous
// evaluation (unscaled units), minimum_norm = A was rank-deficient;
// step_fraction is not known to NLopt and stays 1. residual_inf = the
// smallest |r|_inf met.
//
// Defaults of their own (the registry's entries carry them):
// - residual tolerance 1e-8 instead of 1e-10. Measured floors of |r|_inf:
//   SLSQP 1e-12..1.1e-10 (n = 80 stalls at 1.1e-10 from a guessed arc),
//   AUGLAG 3e-12..2e-10 with axial compliance on. 1e-8 N, N m (joint
//   torques ~0.1 N m) is reached in every case measured; these backends
//   never report converged above it.
// - evaluation budget of nlopt-auglag 5000 instead of 100: a solve takes
//   700..1100 evaluations (penalty continuation over ~12 outer iterations).
//   nlopt takes max_iterations evaluations (10..25 per solve measured).
#pragma once

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

enum class NloptMethod { kSlsqp, kAugmentedLagrangian };

// `nlopt` (SLSQP) and `nlopt-auglag`: the energy form with NLopt.
std::unique_ptr<ForwardBackend> make_nlopt_backend(const ForwardBackendOptions& options, NloptMethod method);

// `nlopt` for the redundant inverse problem (InverseEquilibrium,
// docs/model.md §9): NLOPT_LD_SLSQP from the incoming y (feasible or not) over every
// inverse unknown y = (u, theta, F) at once; every objective. A thin
// translator of the shared InverseProgram (ppcm/problems/inverse_program.hpp)
// to NLopt: the objective with its exact gradient, the forward residual at
// the pose as one equality mconstraint with its dense Jacobian, the actuator
// limits as bounds; every evaluation, the best feasible point and the
// verdict are the program's, and the end goes through finish_inverse_solve.
// `nlopt-global` is the generic multistart strategy
// (ppcm/solvers/multistart.hpp) over `nlopt`.
//
// Scaling. NLopt works on z = y ./ InverseProgram::variable_scale() (q in
// the mean strip length l, psi in rad, joints in 1/sqrt(k), tip forces in
// 2 sqrt(k)/L, moments in sqrt(k)). Against forces in EI/L^2 and moments in
// EI/L it halves the evaluations on `nearest` and `min-energy` (measured at
// 3 poses: 211 -> 111 at n = 20, 229 -> 102 at n = 80); cond(J diag(s)) is
// ~1e3 at n = 20 and 80. The constraints stay in their units (m, rad, N,
// N m), with NLopt's feasibility tolerance equal to constraint_tolerance on
// every row, so NLopt's "feasible" is ours. Bounds are in z; xtol_abs is
// 1e-10 per z variable; ftol is off.
//
// The end of a run: if SLSQP's last point misses feasibility by a little
// (|r|_inf < 1e3 constraint_tolerance), up to 3 minimum-norm Gauss-Newton
// projections onto r = 0 are taken (they move y by O(|r|)). SLSQP also ends
// by its own tests short of stationarity, when its line search shrinks the
// steps to nothing (seen on the stiffness objectives): it is then restarted
// from that point (a fresh quasi-Newton Hessian), at most 4 runs in all
// within the evaluation budget. kConverged exactly when SLSQP ended by its
// own tests (SUCCESS, XTOL_REACHED, FTOL_REACHED, ROUNDOFF_LIMITED) and
// InverseProgram::judge passes at the final point (feasible, within the
// limits, projected gradient in z <= kStationarityTolerance relative).
// SLSQP's floor of the projected gradient on `max-stiffness` at n = 80 is
// 1e-6..3e-5 relative (confirmed by differences along the solution set), so
// some of those runs end kNoProgress. Otherwise: its own tests at a point
// the verdict refuses -> kNoProgress; MAXEVAL_REACHED -> kIterationLimit;
// any other end (FAILURE, INVALID_ARGS, OUT_OF_MEMORY, FORCED_STOP without
// a best feasible point) -> kNumericalFailure with NLopt's error message; an
// objective that cannot be evaluated at the start -> kNumericalFailure.
// Not converged, *y is the best feasible point within the bounds met
// (lowest objective; the start if it was one), else SLSQP's last.
//
// options.max_iterations bounds the objective evaluations of a solve, its
// restarts included (one per SQP iteration plus line-search trials).
// iterations in the report = objective evaluations; history = one record
// per evaluation (|r|_inf, |dy|_inf from the previous one; none where the
// objective could not be evaluated, as SLSQP then asks for no constraints).
// stop_when_feasible: the first evaluated point feasible within the bounds
// ends the run (nlopt_force_stop), converged.
std::unique_ptr<InverseBackend> make_nlopt_inverse_backend(const InverseBackendOptions& options);

}  // namespace ppcm
