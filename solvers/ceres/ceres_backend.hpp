#pragma once

#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

// `ceres`: Ceres least squares on the forward residual with its analytic
// Jacobian; `ceres-numeric`: the same with Ceres' numeric differentiation.
std::unique_ptr<ForwardBackend> make_ceres_backend(const ForwardBackendOptions& options, bool numeric_derivatives);

}  // namespace ppcm
