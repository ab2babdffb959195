// `nlopt` and `nlopt-auglag`: the forward equilibrium in its energy form
// (EnergyEquilibrium, MODEL.md §5) with NLopt: minimise the total potential V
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
// Defaults of their own (the shared ForwardBackendOptions defaults, when
// passed unchanged, are replaced; any other value is used as given):
// - residual tolerance kNloptDefaultResidualTolerance = 1e-8 instead of
//   1e-10. Measured floors of |r|_inf: SLSQP 1e-12..1.1e-10 (n = 80 stalls at
//   1.1e-10 from a guessed arc), AUGLAG 3e-12..2e-10 with axial compliance
//   on. 1e-8 N, N m (joint torques ~0.1 N m) is reached in every case
//   measured; these backends never report converged above it.
// - evaluation budget of nlopt-auglag kNloptAuglagDefaultMaxEvaluations =
//   5000 instead of 100: a solve takes 700..1100 evaluations (penalty
//   continuation over ~12 outer iterations). nlopt takes max_iterations
//   evaluations (10..25 per solve measured).
#pragma once

#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

enum class NloptMethod { kSlsqp, kAugmentedLagrangian };

inline constexpr double kNloptDefaultResidualTolerance = 1e-8;
inline constexpr int kNloptAuglagDefaultMaxEvaluations = 5000;

// `nlopt` (SLSQP) and `nlopt-auglag`: the energy form with NLopt.
std::unique_ptr<ForwardBackend> make_nlopt_backend(const ForwardBackendOptions& options, NloptMethod method);

}  // namespace ppcm
