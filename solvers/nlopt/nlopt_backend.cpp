#include "ppcm/solvers/nlopt/nlopt_backends.hpp"

#include <algorithm>
#include <nlopt.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>
#include <utility>
#include <vector>

#include <Eigen/QR>

#include "nlopt_handle.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;
using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

using nlopt_detail::OptHandle;

// The energy form as NLopt sees it, plus the forward criterion at every
// objective evaluation.
//
// NLopt works on z = x ./ scale with scale = 1/sqrt(k) on the joints, so the
// elastic energy is 1/2 |z|^2: revolute (EI/l) and axial (EA/l, ~10^7 times
// stiffer) joints then have the same curvature, which the quasi-Newton
// methods' identity start assumes. The pose keeps its units (m, rad).
//
// At each evaluation the tip wrenches are recovered from stationarity and
// the point is judged by the forward residual, as every backend is; the
// first point that meets the tolerance stops NLopt (nlopt_force_stop).
class NloptEnergyProblem {
 public:
  NloptEnergyProblem(const ForwardEquilibrium& forward, const EnergyEquilibrium& energy, double tolerance,
                     int max_evaluations)
      : forward_(forward),
        energy_(energy),
        n_(energy.layout().size()),
        tolerance_(tolerance),
        max_evaluations_(max_evaluations),
        scale_(Eigen::VectorXd::Ones(n_)),
        data_(energy.make_data()),
        forward_data_(forward.make_data()),
        x_(n_),
        x_prev_(n_),
        z_cached_(n_),
        gradient_(n_),
        constraints_(EnergyLayout::kNumConstraints),
        residual_(forward.layout().size()),
        jacobian_(EnergyLayout::kNumConstraints, n_),
        multiplier_solver_(n_, EnergyLayout::kNumConstraints) {
    const EnergyLayout& L = energy.layout();
    for (int j = 0; j < kNumLimbs; ++j)
      scale_.segment(L.theta(j), L.np) = energy.chain(j).passive_stiffness.cwiseSqrt().cwiseInverse();
  }

  int size() const { return n_; }
  Eigen::VectorXd to_scaled(const Eigen::VectorXd& x) const { return x.cwiseQuotient(scale_); }
  // Per-variable steps in z below which a joint's torque k dtheta, or the
  // pose (m, rad), changes by less than t.
  Eigen::VectorXd step_tolerance(double t) const { return t * scale_; }
  void attach(nlopt_opt opt) { opt_ = opt; }

  int evaluations() const { return evaluations_; }
  bool evaluation_failed() const { return evaluation_failed_; }
  bool budget_exhausted() const { return !criterion_met() && evaluations_ >= max_evaluations_; }
  bool criterion_met() const { return best_residual_ <= tolerance_; }
  double best_residual() const { return best_residual_; }
  bool best_minimum_norm() const { return best_minimum_norm_; }
  const Eigen::VectorXd& best_state() const { return best_state_; }
  std::vector<IterationRecord>& history() { return history_; }

  static double objective(unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<NloptEnergyProblem*>(self);
    if (p.stopped_) return p.answer_after_stop(n, grad);
    ++p.evaluations_;
    if (!p.evaluate(z)) return p.stop_on_failure();
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = p.gradient_.cwiseProduct(p.scale_);
    p.judge();
    return p.energy_value_;
  }

  static void closure(unsigned m, double* c, unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<NloptEnergyProblem*>(self);
    if (p.stopped_) {
      Eigen::Map<Eigen::VectorXd>(c, m).setZero();
      if (grad) Eigen::Map<RowMajorMatrix>(grad, m, n).setZero();
      return;
    }
    if (!p.evaluate(z)) {
      p.stop_on_failure();
      return;
    }
    Eigen::Map<Eigen::VectorXd>(c, m) = p.constraints_;
    if (grad) Eigen::Map<RowMajorMatrix>(grad, m, n) = p.jacobian_ * p.scale_.asDiagonal();
  }

 private:
  // Energy, gradient, constraints and their Jacobian at z, unless z is the
  // point of the last evaluation (NLopt asks for the objective and then the
  // constraints at one point). False where they cannot be evaluated.
  bool evaluate(const double* z) {
    const Eigen::Map<const Eigen::VectorXd> zm(z, n_);
    if (cache_valid_ && zm == z_cached_) return true;
    cache_valid_ = false;
    z_cached_ = zm;
    x_ = zm.cwiseProduct(scale_);
    if (!energy_.evaluate_constraints(x_, &constraints_, data_)) return false;
    energy_.constraint_jacobian(data_, &jacobian_);
    energy_.energy_gradient(x_, &gradient_);
    energy_value_ = energy_.energy(x_);
    cache_valid_ = std::isfinite(energy_value_) && gradient_.allFinite() && jacobian_.allFinite();
    return cache_valid_;
  }

  double stop_on_failure() {
    evaluation_failed_ = true;
    stop();
    return HUGE_VAL;
  }

  void stop() {
    stopped_ = true;
    if (opt_) nlopt_force_stop(opt_);
  }

  // AUGLAG's truncated-Newton subproblem does not look at the stop flag
  // until its own tests; calls after the stop are neither evaluated nor
  // counted, and a zero gradient (with zero constraint gradients) ends it at
  // its next gradient test.
  double answer_after_stop(unsigned n, double* grad) const {
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n).setZero();
    return energy_value_;
  }

  // The tip wrenches at x_: A^T lambda = grad V in the least-squares sense,
  // by a complete orthogonal decomposition (minimum norm where A is
  // rank-deficient, e.g. straight parallel strips, docs/model.md §14); what is
  // left of that equation is the joint and platform rows of the forward
  // residual, the closure c its closure rows. Records the evaluation, keeps
  // the best point, stops NLopt at the criterion or the budget.
  void judge() {
    multiplier_solver_.compute(jacobian_.transpose());
    const Multipliers lambda = multiplier_solver_.solve(gradient_);
    IterationRecord rec;
    rec.iteration = evaluations_;
    rec.minimum_norm = multiplier_solver_.rank() < EnergyLayout::kNumConstraints;
    Eigen::VectorXd state = forward_state(forward_, x_, lambda);
    rec.residual_inf = forward_.evaluate(state, &residual_, nullptr, forward_data_) && residual_.allFinite()
                           ? residual_.lpNorm<Eigen::Infinity>()
                           : HUGE_VAL;
    rec.step_inf = evaluations_ > 1 ? (x_ - x_prev_).lpNorm<Eigen::Infinity>() : 0.0;
    x_prev_ = x_;
    history_.push_back(rec);
    if (rec.residual_inf < best_residual_) {
      best_residual_ = rec.residual_inf;
      best_minimum_norm_ = rec.minimum_norm;
      best_state_ = std::move(state);
    }
    // NLopt's maxeval is only approximate for AUGLAG (its subproblem checks
    // it between line searches, and a remaining budget of 0 means none), so
    // the budget is enforced here, for both methods.
    if (criterion_met() || budget_exhausted()) stop();
  }

  const ForwardEquilibrium& forward_;
  const EnergyEquilibrium& energy_;
  const int n_;
  const double tolerance_;
  const int max_evaluations_;
  Eigen::VectorXd scale_;
  EnergyData data_;
  ForwardData forward_data_;
  Eigen::VectorXd x_, x_prev_, z_cached_, gradient_, constraints_, residual_;
  Eigen::MatrixXd jacobian_;
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> multiplier_solver_;
  double energy_value_ = 0.0;
  bool cache_valid_ = false;
  nlopt_opt opt_ = nullptr;
  bool stopped_ = false;

  int evaluations_ = 0;
  bool evaluation_failed_ = false;
  double best_residual_ = HUGE_VAL;
  bool best_minimum_norm_ = false;
  Eigen::VectorXd best_state_;
  std::vector<IterationRecord> history_;
};

SolveStatus status_of(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS:
    case NLOPT_STOPVAL_REACHED:
    case NLOPT_FTOL_REACHED:
    case NLOPT_XTOL_REACHED:
    case NLOPT_ROUNDOFF_LIMITED: return SolveStatus::kNoProgress;  // stopped short of the forward criterion
    case NLOPT_MAXEVAL_REACHED:
    case NLOPT_MAXTIME_REACHED: return SolveStatus::kIterationLimit;
    default: return SolveStatus::kNumericalFailure;  // FAILURE, INVALID_ARGS, OUT_OF_MEMORY, FORCED_STOP
  }
}

class NloptBackend final : public ForwardBackend {
 public:
  NloptBackend(const ForwardBackendOptions& options, NloptMethod method) : options_(options), method_(method) {}

  std::string name() const override { return method_ == NloptMethod::kSlsqp ? "nlopt" : "nlopt-auglag"; }

  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    SolveGuard finish(name());
    if (!finish.open(options_, *x, problem.layout().size())) return finish.report();
    SolveReport& rep = finish.report();
    const bool slsqp = method_ == NloptMethod::kSlsqp;
    const double tol = options_.residual_tolerance;
    const int max_evaluations = options_.max_iterations;

    EnergyEquilibrium energy(problem.manipulator(), problem.inputs(), problem.load());
    NloptEnergyProblem p(problem, energy, tol, max_evaluations);
    const unsigned n = static_cast<unsigned>(p.size());
    Eigen::VectorXd z = p.to_scaled(energy_variables(problem, *x));
    if (!z.allFinite()) return finish(SolveStatus::kNumericalFailure, "the start state is not finite");

    const nlopt_algorithm algorithm = slsqp ? NLOPT_LD_SLSQP : NLOPT_AUGLAG;
    OptHandle opt(nlopt_create(algorithm, n));
    if (!opt) return finish(SolveStatus::kNumericalFailure, "NLopt could not create the optimiser");
    p.attach(opt.get());
    // NLopt's own tests are only the fallback that ends a stalled run: a
    // closure within tol/10 counts as feasible, and steps that change no
    // joint torque or pose coordinate by tol/10 end the run (XTOL_REACHED).
    // Energy changes (ftol) are off: at the accuracy sought they are below
    // the rounding of V (~1e-16 |V|).
    const Eigen::VectorXd closure_tol = Eigen::VectorXd::Constant(EnergyLayout::kNumConstraints, 0.1 * tol);
    const Eigen::VectorXd step_tol = p.step_tolerance(0.1 * tol);
    nlopt_result setup = nlopt_set_min_objective(opt.get(), &NloptEnergyProblem::objective, &p);
    if (setup > 0)
      setup = nlopt_add_equality_mconstraint(opt.get(), EnergyLayout::kNumConstraints, &NloptEnergyProblem::closure,
                                             &p, closure_tol.data());
    if (setup > 0) setup = nlopt_set_xtol_abs(opt.get(), step_tol.data());
    if (setup > 0) setup = nlopt_set_maxeval(opt.get(), max_evaluations);
    if (setup > 0 && !options_.deadline.none())
      setup = nlopt_set_maxtime(opt.get(), std::max(1e-3, options_.deadline.remaining_s()));
    if (setup > 0 && !slsqp) {
      // The subproblems min V + rho/2 |c + lambda/rho|^2 grow stiff as rho
      // grows; L-BFGS stalls on them (|r| 1e-8..1e-5 in 5000 evaluations),
      // the preconditioned truncated Newton does not. Its own stopping
      // tests (gradient, rounding) are kept.
      OptHandle local(nlopt_create(NLOPT_LD_TNEWTON_PRECOND_RESTART, n));
      if (!local) return finish(SolveStatus::kNumericalFailure, "NLopt could not create the local optimiser");
      setup = nlopt_set_local_optimizer(opt.get(), local.get());  // copies it
    }
    if (setup <= 0) return finish(SolveStatus::kInvalidOptions, nlopt_detail::refused_setup_message(opt.get(), setup));

    double f_min = 0.0;
    nlopt_result result = nlopt_optimize(opt.get(), z.data(), &f_min);
    // SLSQP can stop on its step test short of the criterion (its
    // quasi-Newton Hessian gone stale: with axial joints, |r| 1.3e-8 from
    // one start and 4e-10 from the same start moved by 1e-12). Restarted
    // from its best point, with a fresh Hessian, while that improves it.
    int restarts = 0;
    while (slsqp && restarts < kMaxRestarts && (result == NLOPT_XTOL_REACHED || result == NLOPT_ROUNDOFF_LIMITED) &&
           !p.criterion_met() && !p.evaluation_failed() && !p.budget_exhausted() && !options_.deadline.passed() &&
           p.best_state().size() == problem.layout().size()) {  // none where no forward residual was finite
      const double before = p.best_residual();
      z = p.to_scaled(energy_variables(problem, p.best_state()));
      ++restarts;
      setup = nlopt_set_maxeval(opt.get(), max_evaluations - p.evaluations());
      if (setup > 0 && !options_.deadline.none())
        setup = nlopt_set_maxtime(opt.get(), std::max(1e-3, options_.deadline.remaining_s()));
      if (setup <= 0) break;
      result = nlopt_optimize(opt.get(), z.data(), &f_min);
      if (!(p.best_residual() < before)) break;
    }
    rep.iterations = p.evaluations();
    rep.history = std::move(p.history());
    rep.residual_inf = p.best_residual();

    const char* const algorithm_name = nlopt_algorithm_to_string(algorithm);
    std::ostringstream os;
    const auto evaluations = [&] {
      os << rep.iterations << " objective evaluation" << (rep.iterations == 1 ? "" : "s");
    };
    const auto restarted = [&] {
      if (restarts > 0) os << " (" << restarts << " restart" << (restarts == 1 ? "" : "s") << " from the best point)";
    };
    if (p.criterion_met()) {
      os << "converged in ";
      evaluations();
      restarted();
      os << ", |r|_inf = " << rep.residual_inf;
      if (p.best_minimum_norm()) os << " (the tip wrenches are not unique: minimum-norm multipliers)";
      *x = p.best_state();
      return finish(SolveStatus::kConverged, os.str());
    }
    SolveStatus status = status_of(result);
    if (p.evaluation_failed()) {
      os << algorithm_name << ": the energy form is not finite at a trial point, after ";
      evaluations();
      restarted();
      status = SolveStatus::kNumericalFailure;
    } else if (p.budget_exhausted()) {
      os << algorithm_name << " stopped at its budget (MAXEVAL_REACHED) of ";
      evaluations();
      restarted();
      status = SolveStatus::kIterationLimit;
    } else {
      os << algorithm_name << " ended with " << nlopt_result_to_string(result) << " after ";
      evaluations();
      restarted();
      if (const char* err = nlopt_get_errmsg(opt.get())) os << " (" << err << ")";
    }
    os << "; smallest |r|_inf = " << rep.residual_inf << " > " << tol;
    return finish(status, os.str());
  }

 private:
  ForwardBackendOptions options_;
  NloptMethod method_;
  static constexpr int kMaxRestarts = 2;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_nlopt_backend(const ForwardBackendOptions& options, NloptMethod method) {
  return std::make_unique<NloptBackend>(options, method);
}

}  // namespace ppcm
