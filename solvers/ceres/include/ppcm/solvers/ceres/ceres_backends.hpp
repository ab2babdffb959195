// The Ceres backends (forward and inverse); Ceres' headers stay in the .cpp files.
#pragma once

#include <memory>
#include <string>

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

// `ceres`: Ceres' Levenberg-Marquardt (dense QR) on the forward residual of
// ForwardEquilibrium with its closed-form Jacobian, the named variable blocks
// (theta_1..3, F_1..3, pose) as the parameter blocks of one cost function.
// `ceres-numeric`: the same residual with Ceres' central differences
// (DynamicNumericDiffCostFunction), for comparison.
//
// Both are judged on the common criterion |r|_inf <= residual_tolerance,
// checked after every iteration (Ceres' own tolerances only catch a minimum
// of |r|^2 that is no root, reported as kNoProgress). The numeric variant
// reaches the default 1e-10 as well, so it keeps it: the residual itself is
// exact, and the error of the differenced Jacobian (roundoff eps/h ~ 1e-10
// relative for Ceres' relative step h = 1e-6) only slows the convergence by
// a factor of that order per iteration (measured: the same iteration counts
// and final residuals, 1e-11 to 1e-15, as `ceres` at n = 20 and 80).
//
// SolveReport::iterations counts Ceres' iterations, rejected trust-region
// steps included; history holds, per iteration, the exact forward |r|_inf
// at the iterate, the inf-norm of the accepted change (0 when rejected) and
// step_fraction 1 (accepted) or 0 (rejected).
std::unique_ptr<ForwardBackend> make_ceres_backend(const ForwardBackendOptions& options, bool numeric_derivatives);

// The linear solver of each Levenberg-Marquardt step (Ceres' names).
enum class CeresLinearSolver {
  kDenseQr,               // DENSE_QR on the whole Jacobian: the paper's set-up, `ceres`
  kDenseNormalCholesky,   // DENSE_NORMAL_CHOLESKY
  kDenseSchur,            // DENSE_SCHUR: theta_1..3 eliminated, a dense 12 x 12 reduced system
  kSparseSchur,           // SPARSE_SCHUR: the same, the reduced system sparse (SuiteSparse)
  kSparseNormalCholesky,  // SPARSE_NORMAL_CHOLESKY (SuiteSparse CHOLMOD) on J^T J
};

// How the forward Ceres backend poses the problem to Ceres. The default is
// `ceres` (the paper's set-up): one cost function over the whole residual,
// DENSE_QR.
//
// block_structure: the residual in the blocks the equations have, so that
// Ceres sees the sparsity:
//   limb j      rows closure_j and joints_j, on theta_j, F_j and pose
//   platform    rows platform, on F_1, F_2, F_3 and pose
// Their rows and columns are copied from one evaluation of
// ForwardEquilibrium (residual and dense closed-form Jacobian) per point,
// made in a ceres::EvaluationCallback: the residual is still posed only in
// problems/. The Schur solvers eliminate theta_1..3 (elimination group 0;
// F_1..3 and pose in group 1). The Problem is built once per size and kept
// by the backend object, the state copied in and out of it; the exact
// residual of the history is taken from that same evaluation. Schur solvers
// need block_structure; numeric derivatives do not go with it.
struct CeresForwardConfig {
  bool numeric_derivatives = false;
  bool block_structure = false;
  CeresLinearSolver linear_solver = CeresLinearSolver::kDenseQr;
  int num_threads = 1;  // Ceres' evaluation and linear algebra threads
  std::string name;     // the reported name; empty: "ceres" / "ceres-numeric"
};

// What a fair Ceres expert would choose on this block structure: the blocks
// above with SPARSE_NORMAL_CHOLESKY (SuiteSparse CHOLMOD, which Debian's
// Ceres is built with), reported as "ceres-sparse" (in the registry under
// that name). Measured warm at n = 20 / 40 / 160 / 640 (one solve, 3
// iterations): SPARSE_NORMAL_CHOLESKY 0.23 / 0.82 / 31 / 3700 ms,
// DENSE_SCHUR 0.38 / 1.5 / 54 / 4800, SPARSE_SCHUR 0.39 / 1.3 / 50 / 4500,
// DENSE_NORMAL_CHOLESKY 0.39 / 1.6 / 94, DENSE_QR 0.99 / 4.0 / 200 (the
// paper-like one cost function: DENSE_QR 1.1 / 7.2 / 203). Every one of
// them factorises each limb's dense n x n joint block, O(n^3) per
// iteration: CHOLMOD's supernodal Cholesky of J^T J does it in BLAS, while
// the Schur eliminator also inverts the block in Ceres' own small-matrix
// kernels. Two threads gained 10-20 % from n = 40 on, on a shared 2-core
// machine, and cost at n = 5: one thread, like every other backend.
CeresForwardConfig ceres_expert_forward_config();

std::unique_ptr<ForwardBackend> make_ceres_backend(const ForwardBackendOptions& options,
                                                   const CeresForwardConfig& config);

// `ceres` for the inverse problem: the constraints as a strongly weighted
// soft term (a quadratic penalty) in one Ceres least-squares problem,
//   min 1/2 w^2 |R(y)|^2 + 1/2 |r_o(y)|^2   over y = (u, theta, F),
// Levenberg-Marquardt (dense QR), the actuator limits as bounds on the u
// block. The objective enters through its least-squares form
// (InverseObjective::residuals, 1/2 |r_o|^2 = f; required_forms() has
// kLeastSquares), whatever it is: nearest sqrt(W) (u - u_ref), min-energy
// sqrt(k_p) theta, target-stiffness sqrt(2) vec(K_t^-1/2 K K_t^-1/2 - I),
// max-stiffness sqrt(2) L^T e (C = L L^T). Where r_o cannot be evaluated (a
// stiffness objective at an unstable trial point) LM rejects the step.
// Where r_o is far from 0 at the optimum, the Gauss-Newton model misses its
// curvature (and the constraints', -lambda . d2R) and LM converges linearly
// (measured at n = 20 from feasible starts: target-stiffness 5-7 iterations
// for an attainable target, 75-77 for 1.3 times the start's stiffness,
// Ipopt 14-27; max-stiffness 350-370, ~2700 from one start, Ipopt 27-36;
// no help from non-monotonic steps, dogleg, inner iterations or looser
// early stages); and, a local method with other steps, it can end in
// another local minimum than Ipopt from the same start.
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
// Each stage stops when Ceres' gradient (grad f + w^2 J^T R) is below 1e-6
// of |grad f|_inf (the last one also needs |R|_inf <= the tolerance). The
// end point is judged like every inverse backend's (finish_inverse_solve:
// InverseProgram::judge, feasibility, limits, projected-gradient
// stationarity); otherwise y is the best feasible point met and the status
// says why. SolveReport::iterations counts all Ceres iterations (rejected
// trust-region steps included); history holds the exact |R|_inf after each.
std::unique_ptr<InverseBackend> make_ceres_inverse_backend(const InverseBackendOptions& options);

}  // namespace ppcm
