#pragma once

#include "ppcm/solvers/forward_backend.hpp"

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

}  // namespace ppcm
