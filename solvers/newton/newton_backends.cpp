#include "newton_backends.hpp"

#include <type_traits>

#include "ppcm/solvers/dense_newton_system.hpp"
#include "ppcm/problems/forward_residual.hpp"
#include "structured_forward_system.hpp"

namespace ppcm {

NewtonOptions newton_options_from(const ForwardBackendOptions& options) {
  NewtonOptions o;
  o.max_iterations = options.max_iterations;
  o.residual_tolerance = options.residual_tolerance;
  return o;
}

namespace {

// The same iteration for both; only the linear algebra of a step differs.
template <typename System>
class NewtonBackend final : public ForwardBackend {
 public:
  NewtonBackend(std::string name, const ForwardBackendOptions& o) : name_(std::move(name)), options_(newton_options_from(o)) {}
  std::string name() const override { return name_; }
  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    SolveReport rep;
    if constexpr (std::is_same_v<System, DenseNewtonSystem>) {
      ForwardResidual residual(problem);
      DenseNewtonSystem system(residual, options_.singular_rcond);
      rep = newton_solve(system, options_, x);
    } else {
      StructuredForwardSystem system(problem, options_.singular_rcond);
      rep = newton_solve(system, options_, x);
    }
    rep.solver = name_;
    return rep;
  }

 private:
  std::string name_;
  NewtonOptions options_;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_dense_newton_backend(const ForwardBackendOptions& o) {
  return std::make_unique<NewtonBackend<DenseNewtonSystem>>("newton-dense", o);
}
std::unique_ptr<ForwardBackend> make_structured_newton_backend(const ForwardBackendOptions& o) {
  return std::make_unique<NewtonBackend<StructuredForwardSystem>>("newton", o);
}

}  // namespace ppcm
