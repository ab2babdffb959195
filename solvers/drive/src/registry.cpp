#include "ppcm/solvers/registry.hpp"

#include <stdexcept>

#include "ppcm/solvers/multistart.hpp"
#include "ppcm/solvers/newton/newton_backends.hpp"
// The optional backends (PPCM_WITH_CERES, ... in CMake): the registry lists
// only those built.
#ifdef PPCM_HAVE_CERES
#include "ppcm/solvers/ceres/ceres_backends.hpp"
#endif
#ifdef PPCM_HAVE_IPOPT
#include "ppcm/solvers/ipopt/ipopt_backends.hpp"
#endif
#ifdef PPCM_HAVE_NLOPT
#include "ppcm/solvers/nlopt/nlopt_backends.hpp"
#endif

namespace ppcm {

namespace {

ForwardBackendOptions forward_defaults(int max_iterations, double tolerance) {
  ForwardBackendOptions o;
  o.max_iterations = max_iterations;
  o.residual_tolerance = tolerance;
  return o;
}

template <typename Entry>
const Entry* lookup(const std::vector<Entry>& entries, const std::string& name) {
  for (const Entry& e : entries)
    if (e.name == name) return &e;
  return nullptr;
}

template <typename Entry>
const Entry& find(const std::vector<Entry>& entries, const std::string& name, const char* what) {
  if (const Entry* e = lookup(entries, name)) return *e;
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
#ifdef PPCM_HAVE_CERES
      {"ceres", "Ceres Levenberg-Marquardt on the residual, closed-form Jacobian", forward_defaults(100, 1e-10), true,
       [](const ForwardBackendOptions& o) { return make_ceres_backend(o, false); }},
      {"ceres-numeric", "Ceres Levenberg-Marquardt, central-difference Jacobian", forward_defaults(100, 1e-10), true,
       [](const ForwardBackendOptions& o) { return make_ceres_backend(o, true); }},
      // What a Ceres expert would choose: the residual in its limb and platform
      // blocks, SPARSE_NORMAL_CHOLESKY (the fastest measured), the Problem kept.
      {"ceres-sparse", "Ceres Levenberg-Marquardt on the residual's limb blocks, sparse Cholesky", forward_defaults(100, 1e-10),
       true, [](const ForwardBackendOptions& o) { return make_ceres_backend(o, ceres_expert_forward_config()); }},
#endif
#ifdef PPCM_HAVE_IPOPT
      {"ipopt", "Ipopt on the energy form, exact Hessian (serialised: MUMPS)", forward_defaults(100, 1e-10), false,
       [](const ForwardBackendOptions& o) { return make_ipopt_backend(o); }},
      // For a sequence of nearby solves: the TNLP and Ipopt's set-up kept (ReOptimizeTNLP).
      {"ipopt-warm", "Ipopt as `ipopt`, its set-up kept between solves (ReOptimizeTNLP)", forward_defaults(100, 1e-10),
       false, [](const ForwardBackendOptions& o) { return make_ipopt_backend(o, ipopt_warm_forward_config()); }},
#endif
#ifdef PPCM_HAVE_NLOPT
      // NLopt's floors of |r|_inf are 1e-12..2e-10 (see nlopt_backends.hpp): 1e-8.
      {"nlopt", "NLopt SLSQP on the energy form", forward_defaults(100, 1e-8), true,
       [](const ForwardBackendOptions& o) { return make_nlopt_backend(o, NloptMethod::kSlsqp); }},
      // A solve takes 700..1100 evaluations (penalty continuation).
      {"nlopt-auglag", "NLopt augmented Lagrangian + truncated Newton on the energy form", forward_defaults(5000, 1e-8),
       true, [](const ForwardBackendOptions& o) { return make_nlopt_backend(o, NloptMethod::kAugmentedLagrangian); }},
#endif
  };
  return entries;
}

const std::vector<InverseBackendEntry>& inverse_backends() {
  static const std::vector<InverseBackendEntry> entries{
      {"newton", "Gauss-Newton on `nearest` along the solution set, O(n) per iteration", {}, true, make_inverse_newton_backend},
#ifdef PPCM_HAVE_IPOPT
      {"ipopt", "Ipopt interior point, exact gradients, L-BFGS Hessian (serialised: MUMPS)", {}, false,
       make_ipopt_inverse_backend},
#endif
#ifdef PPCM_HAVE_NLOPT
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
#endif
#ifdef PPCM_HAVE_CERES
      {"ceres", "Ceres Levenberg-Marquardt on a staged quadratic penalty (least-squares objectives)", {}, true,
       make_ceres_inverse_backend},
#endif
  };
  return entries;
}

const ForwardBackendEntry& forward_backend(const std::string& name) { return find(forward_backends(), name, "solver"); }
const InverseBackendEntry& inverse_backend(const std::string& name) {
  return find(inverse_backends(), name, "inverse solver");
}
std::vector<std::string> forward_backend_names() { return names(forward_backends()); }
std::vector<std::string> inverse_backend_names() { return names(inverse_backends()); }
bool has_forward_backend(const std::string& name) { return lookup(forward_backends(), name) != nullptr; }
bool has_inverse_backend(const std::string& name) { return lookup(inverse_backends(), name) != nullptr; }

// Ipopt is the most robust on loaded poses and takes every objective;
// `newton` is always built.
std::string default_inverse_backend() { return has_inverse_backend("ipopt") ? "ipopt" : "newton"; }
// An energy minimiser when one is built (follow_path tries newton after it).
std::string default_snap_backend() {
  for (const char* name : {"ipopt", "nlopt"})
    if (has_forward_backend(name)) return name;
  return "newton";
}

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
