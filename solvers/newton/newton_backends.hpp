#pragma once

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm {

// `newton-dense`: the paper's full (3n + 12) Newton iteration, O(n^3).
std::unique_ptr<ForwardBackend> make_dense_newton_backend(const ForwardBackendOptions& options);
// `newton`: the same iteration with the limbs eliminated, O(n).
std::unique_ptr<ForwardBackend> make_structured_newton_backend(const ForwardBackendOptions& options);

NewtonOptions newton_options_from(const ForwardBackendOptions& options);

}  // namespace ppcm
