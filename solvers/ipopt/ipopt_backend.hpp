#pragma once

#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

// `ipopt`: least potential energy subject to closure (the energy form), exact
// derivatives; the tip wrenches are the constraint multipliers.
// Debian's Ipopt (MUMPS) is not thread-safe: never solve in parallel threads.
std::unique_ptr<ForwardBackend> make_ipopt_backend(const ForwardBackendOptions& options);

}  // namespace ppcm
