#include "ppcm/solvers/newton/newton_backends.hpp"

#include <sstream>
#include <type_traits>

#include "ppcm/solvers/dense_newton_system.hpp"
#include "ppcm/problems/forward_residual.hpp"
#include "energy_descent.hpp"
#include "structured_forward_system.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"

namespace ppcm {
namespace {

NewtonOptions newton_options_from(const ForwardBackendOptions& options) {
  NewtonOptions o;
  o.max_iterations = options.max_iterations;
  o.residual_tolerance = options.residual_tolerance;
  o.deadline = options.deadline;
  return o;
}

// The same iteration for both; only the linear algebra of a step differs.
template <typename System>
class NewtonBackend final : public ForwardBackend {
 public:
  NewtonBackend(std::string name, const ForwardBackendOptions& o)
      : name_(std::move(name)), options_(newton_options_from(o)), seek_stable_(o.seek_stable) {}
  std::string name() const override { return name_; }
  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    return solve_deflated(problem, Deflation{}, x);
  }
  bool supports_deflation() const override { return true; }
  SolveReport solve_deflated(const ForwardEquilibrium& problem, const Deflation& deflation,
                             Eigen::VectorXd* x) override {
    SolveReport rep;
    const auto run = [&](NewtonSystem& system) {
      if (deflation.roots.empty()) return newton_solve(system, options_, x, &buffers_);
      DeflatedSystem deflated(system, deflation);
      return newton_solve(deflated, options_, x, &buffers_);
    };
    const bool seek = seek_stable_ && deflation.roots.empty();
    const Eigen::VectorXd x0 = seek ? *x : Eigen::VectorXd();  // the start, for seek_stable only
    auto solve_once = [&] {
      if constexpr (std::is_same_v<System, DenseNewtonSystem>) {
        ForwardResidual residual(problem);
        DenseNewtonSystem system(residual, options_.singular_rcond);
        return run(system);
      } else {
        StructuredForwardSystem system(problem, options_.singular_rcond, workspace_);
        return run(system);
      }
    };
    rep = solve_once();
    // Deflated solves look for every root, stable or not.
    // Not after the deadline: the stability analysis alone is O(n^3).
    if (seek && !options_.deadline.passed()) rep = seek_stable(problem, x0, std::move(rep), x, solve_once);
    rep.solver = name_;
    return rep;
  }

 private:
  // Where Newton stalled (from the start) or converged to a saddle (from
  // there, along its critical mode): energy descent, then Newton again.
  template <typename Solve>
  SolveReport seek_stable(const ForwardEquilibrium& problem, const Eigen::VectorXd& x0, SolveReport rep,
                          Eigen::VectorXd* x, Solve&& solve_once) {
    std::ostringstream os;
    if (rep.converged()) {
      const EquilibriumAnalysis a = analyze_forward_state(problem, *x);
      if (a.stable) return rep;
      os << "Newton converged to a saddle (stability margin " << a.stability_margin << ")";
    } else {
      os << "Newton did not converge (" << rep.message << ")";
      *x = x0;
    }
    const Eigen::VectorXd saddle = *x;
    const SolveReport first = rep;
    const EnergyDescentOutcome descent = energy_descent(problem, x, kDescentIterations, options_.deadline);
    os << "; " << descent.message;
    SolveReport again = solve_once();
    again.iterations += first.iterations + descent.iterations;
    if (again.converged()) {
      const EquilibriumAnalysis a = analyze_forward_state(problem, *x);
      again.saddle = !a.stable;
      os << "; then Newton converged in " << again.iterations << " iterations in all, |r|_inf = " << again.residual_inf
         << (a.stable ? "" : ", again at a saddle");
      again.message = os.str();
      return again;
    }
    // Back to what the first Newton run found, if it was an equilibrium.
    if (first.converged()) {
      *x = saddle;
      rep = first;
      rep.saddle = true;
      os << "; Newton from there did not converge: the saddle is returned";
      rep.message = os.str();
      return rep;
    }
    again.message = os.str() + "; then Newton: " + again.message;
    return again;
  }

  std::string name_;
  NewtonOptions options_;
  bool seek_stable_;
  // Reused by every solve of this backend (structured only): a solve
  // allocates nothing once the workspace fits the problem's size.
  StructuredNewtonWorkspace workspace_;
  NewtonBuffers buffers_;  // the iteration's vectors, both kinds
  static constexpr int kDescentIterations = 200;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_dense_newton_backend(const ForwardBackendOptions& o) {
  return std::make_unique<NewtonBackend<DenseNewtonSystem>>("newton-dense", o);
}
std::unique_ptr<ForwardBackend> make_structured_newton_backend(const ForwardBackendOptions& o) {
  return std::make_unique<NewtonBackend<StructuredForwardSystem>>("newton", o);
}

}  // namespace ppcm
