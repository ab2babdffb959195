#include <sstream>

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

namespace {
bool check(int max_iterations, const char* tolerance_name, double tolerance, std::string* why) {
  std::ostringstream os;
  if (max_iterations < 1) os << "max_iterations must be >= 1 (got " << max_iterations << ")";
  else if (!(tolerance > 0)) os << tolerance_name << " must be > 0 (got " << tolerance << ")";
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}
}  // namespace

SolveReport ForwardBackend::solve_deflated(const ForwardEquilibrium&, const Deflation&, Eigen::VectorXd*) {
  SolveGuard guard(name());
  return guard.finish(SolveStatus::kInvalidOptions, "the backend '" + name() + "' cannot deflate");
}

bool ForwardBackendOptions::validate(std::string* why) const {
  return check(max_iterations, "residual_tolerance", residual_tolerance, why);
}

bool InverseBackendOptions::validate(std::string* why) const {
  return check(max_iterations, "constraint_tolerance", constraint_tolerance, why);
}

}  // namespace ppcm
