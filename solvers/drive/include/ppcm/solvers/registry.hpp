// The one registry of backends: per name its kind, a one-line summary, its
// typed options with this backend's own defaults, whether it may run in
// parallel threads, and its factory. The CLI's choices, help and validation
// read it; tests reach every backend through it.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

struct ForwardBackendEntry {
  std::string name;
  std::string summary;
  ForwardBackendOptions defaults;
  bool thread_safe = true;
  std::function<std::unique_ptr<ForwardBackend>(const ForwardBackendOptions&)> make;
};

struct InverseBackendEntry {
  std::string name;
  std::string summary;
  InverseBackendOptions defaults;
  bool thread_safe = true;
  std::function<std::unique_ptr<InverseBackend>(const InverseBackendOptions&)> make;

  // Whether it can take the objective, as the backend itself says.
  bool supports(const InverseObjective& objective) const { return make(defaults)->supports(objective); }
};

const std::vector<ForwardBackendEntry>& forward_backends();
const std::vector<InverseBackendEntry>& inverse_backends();
// Throw std::invalid_argument naming an unknown name and the known ones.
const ForwardBackendEntry& forward_backend(const std::string& name);
const InverseBackendEntry& inverse_backend(const std::string& name);
std::vector<std::string> forward_backend_names();
std::vector<std::string> inverse_backend_names();
// Whether it was built: ceres*, ipopt and nlopt* are optional (CMake's
// PPCM_WITH_CERES, PPCM_WITH_IPOPT, PPCM_WITH_NLOPT); newton* always is.
bool has_forward_backend(const std::string& name);
bool has_inverse_backend(const std::string& name);
// The defaults among those built: the inverse solve's ("ipopt", else
// "newton") and the energy minimiser of a path's snap ("ipopt", else
// "nlopt", else "newton").
std::string default_inverse_backend();
std::string default_snap_backend();

// With the entry's defaults, or with options given in full (start from
// forward_backend(name).defaults to change one).
std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name);
std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name, const ForwardBackendOptions& options);
std::unique_ptr<InverseBackend> make_inverse_backend(const std::string& name);
std::unique_ptr<InverseBackend> make_inverse_backend(const std::string& name, const InverseBackendOptions& options);

}  // namespace ppcm
