#include <stdexcept>

#include "../newton/newton_backends.hpp"
#include "ppcm/solvers/forward_backend.hpp"

namespace ppcm {

std::vector<std::string> forward_backend_names() { return {"newton", "newton-dense"}; }

std::unique_ptr<ForwardBackend> make_forward_backend(const std::string& name, const ForwardBackendOptions& o) {
  if (name == "newton") return make_structured_newton_backend(o);
  if (name == "newton-dense") return make_dense_newton_backend(o);
  std::string known;
  for (const auto& n : forward_backend_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown solver '" + name + "' (known: " + known + ")");
}

}  // namespace ppcm
