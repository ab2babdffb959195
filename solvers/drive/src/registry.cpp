#include "ppcm/solvers/registry.hpp"

#include <stdexcept>

#include "ppcm/solvers/ceres/ceres_backends.hpp"
#include "ppcm/solvers/ipopt/ipopt_backends.hpp"
#include "ppcm/solvers/multistart.hpp"
#include "ppcm/solvers/newton/newton_backends.hpp"
#include "ppcm/solvers/nlopt/nlopt_backends.hpp"

namespace ppcm {

namespace {

ForwardBackendOptions forward_defaults(int max_iterations, double tolerance) {
  ForwardBackendOptions o;
  o.max_iterations = max_iterations;
  o.residual_tolerance = tolerance;
  return o;
}

template <typename Entry>
const Entry& find(const std::vector<Entry>& entries, const std::string& name, const char* what) {
  for (const Entry& e : entries)
    if (e.name == name) return e;
  std::string known;
  for (const Entry& e : entries) known += (known.empty() ? "" : ", ") + e.name;
  throw std::invalid_argument(std::string("unknown ") + what + " '" + name + "' (known: " + known + ")");
}

template <typename Entry>
std::vector<std::string> names(const std::vector<Entry>& entries) {
  std::vector<std::string> out;
  for (const Entry& e : entries) out.push_back(e.name);
  return out;
}

}  // namespace

const std::vector<ForwardBackendEntry>& forward_backends() {
  // Ipopt's MUMPS keeps global state: its solves are serialised process-wide
  // (safe to call from threads, but they wait for each other).
  static const std::vector<ForwardBackendEntry> entries{
      {"newton", "closed-form Newton, limbs eliminated: O(n) per iteration", forward_defaults(100, 1e-10), true,
       make_structured_newton_backend},
      {"newton-dense", "closed-form Newton on the full (3n + 12) system, dense LU: the reference",
       forward_defaults(100, 1e-10), true, make_dense_newton_backend},
      {"ceres", "Ceres Levenberg-Marquardt on the residual, closed-form Jacobian", forward_defaults(100, 1e-10), true,
       [](const ForwardBackendOptions& o) { return make_ceres_backend(o, false); }},
      {"ceres-numeric", "Ceres Levenberg-Marquardt, central-difference Jacobian", forward_defaults(100, 1e-10), true,
       [](const ForwardBackendOptions& o) { return make_ceres_backend(o, true); }},
      {"ipopt", "Ipopt on the energy form, exact Hessian (serialised: MUMPS)", forward_defaults(100, 1e-10), false,
       make_ipopt_backend},
      // NLopt's floors of |r|_inf are 1e-12..2e-10 (see nlopt_backends.hpp): 1e-8.
      {"nlopt", "NLopt SLSQP on the energy form", forward_defaults(100, 1e-8), true,
       [](const ForwardBackendOptions& o) { return make_nlopt_backend(o, NloptMethod::kSlsqp); }},
      // A solve takes 700..1100 evaluations (penalty continuation).
      {"nlopt-auglag", "NLopt augmented Lagrangian + truncated Newton on the energy form", forward_defaults(5000, 1e-8),
       true, [](const ForwardBackendOptions& o) { return make_nlopt_backend(o, NloptMethod::kAugmentedLagrangian); }},
  };
  return entries;
}

const std::vector<InverseBackendEntry>& inverse_backends() {
  static const std::vector<InverseBackendEntry> entries{
      {"newton", "Gauss-Newton on `nearest` along the solution set, O(n) per iteration", {}, true, make_inverse_newton_backend},
      {"ipopt", "Ipopt interior point, exact gradients, L-BFGS Hessian (serialised: MUMPS)", {}, false,
       make_ipopt_inverse_backend},
      {"nlopt", "NLopt SLSQP, exact gradients", {}, true, make_nlopt_inverse_backend},
      {"nlopt-global", "multistart over `nlopt`, seeded by Gauss-Newton walks across the redundancy", {}, true,
       [](const InverseBackendOptions& o) {
         const MultistartOptions m;
         InverseBackendOptions walk = o;
         walk.stop_when_feasible = false;
         walk.max_iterations = m.walk_iterations;
         return make_multistart_backend("nlopt-global", make_nlopt_inverse_backend(o),
                                        make_inverse_newton_backend(walk), o, m);
       }},
      {"ceres", "Ceres Levenberg-Marquardt on a staged quadratic penalty (least-squares objectives)", {}, true,
       make_ceres_inverse_backend},
  };
  return entries;
}

const ForwardBackendEntry& forward_backend(const std::string& name) { return find(forward_backends(), name, "solver"); }
const InverseBackendEntry& inverse_backend(const std::string& name) {
  return find(inverse_backends(), name, "inverse solver");
}
std::vector<std::string> forward_backend_names() { return names(forward_backends()); }
std::vector<std::string> inverse_backend_names() { return names(inverse_backends()); }

std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name) {
  const ForwardBackendEntry& e = forward_backend(name);
  return e.make(e.defaults);
}
std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name, const ForwardBackendOptions& options) {
  return forward_backend(name).make(options);
}
std::unique_ptr<InverseBackend> make_inverse_backend(const std::string& name) {
  const InverseBackendEntry& e = inverse_backend(name);
  return e.make(e.defaults);
}
std::unique_ptr<InverseBackend> make_inverse_backend(const std::string& name, const InverseBackendOptions& options) {
  return inverse_backend(name).make(options);
}

}  // namespace ppcm
