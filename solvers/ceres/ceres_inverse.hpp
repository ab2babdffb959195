#pragma once

#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

// `ceres` for the inverse problem: the constraints as a strongly weighted
// soft term (a quadratic penalty) in one Ceres least-squares problem,
//   min 1/2 w^2 |R(y)|^2 + 1/2 |r_o(y)|^2   over y = (u, theta, F),
// Levenberg-Marquardt (dense QR), the actuator limits as bounds on the u
// block. The objective enters as residuals r_o with 1/2 |r_o|^2 = f
// (checked against the objective at the start):
//   nearest       sqrt(W) (u - u_ref)
//   min-energy    sqrt(k_p) theta, per limb
// Refused (supports() false):
//   max-stiffness     one residual sqrt(2 d~^T C~ d~) gives Gauss-Newton a
//                     rank-one model on the 3-dimensional redundancy, and LM
//                     degenerates to gradient steps (measured: 300 to 500+
//                     iterations, 0.2-0.4 s at n = 20, one of nine cases
//                     short of the default 500);
//   target-stiffness  its nine residuals K_t^-1/2 (K - K_t) K_t^-1/2 need the
//                     target, which the InverseObjective interface hides.
//
// The weight. At the penalty's minimum w^2 R = -lambda (the constraints'
// multipliers), so |R|_inf ~ |lambda|_inf / w^2: w^2 = |lambda|_inf / eps
// leaves a residual eps. lambda is estimated by least squares at the start
// (grad f = J^T lambda), then measured as w^2 |R| at each stage's minimum,
// and eps lowered in stages, 1e-3, 1e-5, 1e-7, then constraint_tolerance/10,
// each from the last one's minimum. A single strong weight from the start
// makes the valley so narrow that LM crawls along the curved solution set
// (measured: no convergence in 500 iterations); a weaker first stage (1e-2)
// was faster but wandered to another local minimum of `nearest`. If the
// last stage still leaves |R|_inf above the tolerance, the objective block
// is removed and the same Ceres problem projects back onto R = 0 (pure
// equilibrium iterations, minimum-norm LM steps). An infeasible start is
// projected the same way first.
//
// The limits. Ceres' bounds only project each step onto the box, and LM's
// projected steps crawl along an active limit; so an input that reaches a
// limit is held there (a SubsetManifold on u) and the stage repeated, and a
// held input is released when its bound multiplier has the wrong sign.
//
// Judged like every inverse backend on the final point: kConverged only if
// |R|_inf <= constraint_tolerance, u within the limits, and first-order
// optimality holds: the part of grad f that no multipliers balance (least
// squares, sign-checked at the limits) is at most 1e-6 of the objective's
// gradient scale |grad f|_inf. Otherwise y is the best feasible point met
// (the (restored) start, if the end point is infeasible or worse) and the
// status says why. SolveReport::iterations counts all Ceres iterations
// (rejected trust-region steps included); history holds the exact |R|_inf
// after each of them.
std::unique_ptr<InverseBackend> make_ceres_inverse_backend(const InverseBackendOptions& options);

}  // namespace ppcm
