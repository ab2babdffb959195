#include <stdexcept>

#include "../ceres/ceres_backend.hpp"
#include "../ceres/ceres_inverse.hpp"
#include "../ipopt/ipopt_backend.hpp"
#include "../ipopt/ipopt_inverse.hpp"
#include "../newton/inverse_newton.hpp"
#include "../newton/newton_backends.hpp"
#include "../nlopt/nlopt_backend.hpp"
#include "../nlopt/nlopt_inverse.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

std::vector<std::string> forward_backend_names() { return {"newton", "newton-dense", "ceres", "ceres-numeric", "ipopt", "nlopt", "nlopt-auglag"}; }

std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name, const ForwardBackendOptions& o) {
  if (name == "newton") return make_structured_newton_backend(o);
  if (name == "newton-dense") return make_dense_newton_backend(o);
  if (name == "ceres") return make_ceres_backend(o, false);
  if (name == "ceres-numeric") return make_ceres_backend(o, true);
  if (name == "ipopt") return make_ipopt_backend(o);
  if (name == "nlopt") return make_nlopt_backend(o, NloptMethod::kSlsqp);
  if (name == "nlopt-auglag") return make_nlopt_backend(o, NloptMethod::kAugmentedLagrangian);
  std::string known;
  for (const auto& n : forward_backend_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown solver '" + name + "' (known: " + known + ")");
}

std::vector<std::string> inverse_backend_names() { return {"newton", "ipopt", "nlopt", "nlopt-global", "ceres"}; }

std::unique_ptr<InverseBackend> make_inverse_backend(const std::string& name, const InverseBackendOptions& o) {
  if (name == "newton") return make_inverse_newton_backend(o);
  if (name == "ipopt") return make_ipopt_inverse_backend(o);
  if (name == "nlopt") return make_nlopt_inverse_backend(o);
  if (name == "nlopt-global") return make_nlopt_global_inverse_backend(o);
  if (name == "ceres") return make_ceres_inverse_backend(o);
  std::string known;
  for (const auto& n : inverse_backend_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown inverse solver '" + name + "' (known: " + known + ")");
}

}  // namespace ppcm
