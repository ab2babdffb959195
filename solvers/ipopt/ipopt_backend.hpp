#pragma once

#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

// `ipopt`: least potential energy subject to closure (the energy form,
// EnergyEquilibrium), with the exact constraint Jacobian and Lagrangian
// Hessian in their block sparsity; the tip wrenches are the constraint
// multipliers. Being a minimiser, it tends to stable equilibria.
// Converged means Ipopt succeeded and the forward residual of the state it
// returns is below options.residual_tolerance, as for every backend. Where
// the closure is singular at the answer (parallel straight strips), the tip
// wrenches returned are the least-norm ones, and the message says so. The
// history holds Ipopt's KKT error per iteration (see the .cpp).
// Debian's Ipopt (MUMPS) is not thread-safe: the backend serialises its
// solves process-wide, so parallel callers wait for each other.
std::unique_ptr<ForwardBackend> make_ipopt_backend(const ForwardBackendOptions& options);

}  // namespace ppcm
