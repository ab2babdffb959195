// The hand-written closed-form Newton backends (forward and inverse).
#pragma once

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm {

// `newton-dense`: the paper's full (3n + 12) Newton iteration, O(n^3).
std::unique_ptr<ForwardBackend> make_dense_newton_backend(const ForwardBackendOptions& options);
// `newton`: the same iteration with the limbs eliminated, O(n).
std::unique_ptr<ForwardBackend> make_structured_newton_backend(const ForwardBackendOptions& options);

// `newton` for the inverse problem: a feasible-path quasi-Newton on
// `nearest`. The first step is Gauss-Newton's, the one closest (in the
// objective's metric) to the reference inputs among those that satisfy
// the linearised equilibrium at the pose; later steps add the Lagrangian's
// curvature learnt by damped BFGS. The limbs' joints are eliminated as in
// the structured forward Newton, leaving 12 equations in (du, dF): O(n)
// per iteration. It stops where Gauss-Newton's step vanishes (the
// first-order optimality conditions of `nearest`) or can no longer show a
// decrease above the round-off of f.
std::unique_ptr<InverseBackend> make_inverse_newton_backend(const InverseBackendOptions& options);

}  // namespace ppcm
