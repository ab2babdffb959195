// `ipopt` for the redundant inverse problem (InverseEquilibrium, MODEL.md §5):
// every inverse unknown y = (u, theta, F) at once under Ipopt's interior
// point method, with
//  - the objective and its exact gradient (every InverseObjective),
//  - the forward residual at the pose as equality constraints, with the
//    exact Jacobian of InverseEquilibrium::evaluate handed over in its block
//    sparsity (ipopt_inverse_jacobian_structure),
//  - the actuator limits as bounds on u, kept strictly (no bound relaxation),
//  - a limited-memory quasi-Newton (L-BFGS) Lagrangian Hessian: the exact
//    one would need the second derivatives of the constraint Jacobian, i.e.
//    third derivatives of the limb kinematics (and fourth ones for the
//    stiffness objectives, whose gradient already uses the third).
// It starts from the incoming y as is (ideally feasible: solve_inverse hands
// over a feasible point at the pose).
//
// Scaling (user scaling): Ipopt works on q in units of the mean strip length
// l, psi in rad, passive joints in 0.1 rad, forces in N and moments in N l;
// the closure rows in l (translation) and rad, the joint rows in the torque
// of a strip bent to 1 rad over its length (EI/l), the platform rows in N
// and N l; the objective is divided
// by its start gradient's max-norm in those units, so that Ipopt's
// stationarity tolerance is relative (the objectives range over 1e-6..1).
//
// kConverged exactly when Ipopt ends with Solve_Succeeded or
// Solved_To_Acceptable_Level AND its final y satisfies |r|_inf <=
// constraint_tolerance AND u is within the limits. Otherwise the status of
// the Ipopt return code (Maximum_Iterations_Exceeded -> kIterationLimit,
// Infeasible_Problem_Detected -> kInfeasible, ...; success at a point that
// fails the checks -> kNoProgress) with a message, and *y is the best
// feasible point within the limits among all the points Ipopt evaluated
// (lowest objective; the start if it is one), else Ipopt's last point.
//
// stop_when_feasible: a feasible start within the limits is returned at
// once; otherwise Ipopt stops after the first iteration that has met one.
// iterations = Ipopt's iterations; history: one record per iteration, with
// the iterate's |r|_inf (Ipopt's unscaled constraint violation), the
// accepted step's max-norm in Ipopt's scaled unknowns and its line-search
// fraction.
//
// Debian's Ipopt (MUMPS) is not thread-safe: all Ipopt solves of the
// process (forward and inverse backends) run one at a time.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

std::unique_ptr<InverseBackend> make_ipopt_inverse_backend(const InverseBackendOptions& options);

// The (row, column) entries of InverseEquilibrium's constraint Jacobian that
// the backend gives Ipopt, all others being zero by construction: limb j's
// closure rows touch (q_j, psi_j, theta_j), its joint rows (q_j, psi_j, the
// lower triangle of theta_j's block, F_j), the platform rows the diagonals
// of F_1..F_3. Exposed for the test that checks it against the dense one.
std::vector<std::pair<int, int>> ipopt_inverse_jacobian_structure(const InverseLayout& layout);

}  // namespace ppcm
