#include "newton_backends.hpp"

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

class DenseNewtonBackend final : public ForwardBackend {
 public:
  explicit DenseNewtonBackend(const ForwardBackendOptions& o) : options_(newton_options_from(o)) {}
  std::string name() const override { return "newton-dense"; }
  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    ForwardResidual residual(problem);
    DenseNewtonSystem system(residual, options_.singular_rcond);
    SolveReport rep = newton_solve(system, options_, x);
    rep.solver = name();
    return rep;
  }

 private:
  NewtonOptions options_;
};

class StructuredNewtonBackend final : public ForwardBackend {
 public:
  explicit StructuredNewtonBackend(const ForwardBackendOptions& o) : options_(newton_options_from(o)) {}
  std::string name() const override { return "newton"; }
  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    StructuredForwardSystem system(problem, options_.singular_rcond);
    SolveReport rep = newton_solve(system, options_, x);
    rep.solver = name();
    return rep;
  }

 private:
  NewtonOptions options_;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_dense_newton_backend(const ForwardBackendOptions& o) {
  return std::make_unique<DenseNewtonBackend>(o);
}
std::unique_ptr<ForwardBackend> make_structured_newton_backend(const ForwardBackendOptions& o) {
  return std::make_unique<StructuredNewtonBackend>(o);
}

}  // namespace ppcm
