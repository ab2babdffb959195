#pragma once

#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

enum class NloptMethod { kSlsqp, kAugmentedLagrangian };

// `nlopt` (SLSQP) and `nlopt-auglag`: the energy form with NLopt.
std::unique_ptr<ForwardBackend> make_nlopt_backend(const ForwardBackendOptions& options, NloptMethod method);

}  // namespace ppcm
