#include "nlopt_backend.hpp"

#include <nlopt.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <sstream>

#include <Eigen/QR>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;
using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

double env_or(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : fallback;
}

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using OptHandle = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

// The energy form as NLopt sees it. NLopt works on z = x ./ scale with
// scale = 1/sqrt(k) on the joints, so that the elastic energy is 1/2 |z|^2:
// revolute (k ~ EI/l) and axial (k ~ EA/l, 10^7 times stiffer) joints then
// have the same curvature, which the quasi-Newton start (identity) assumes.
// The pose keeps its units (m, rad). Every evaluation at z also recovers the
// multipliers and the forward residual there, for the history.
class NloptEnergyProblem {
 public:
  NloptEnergyProblem(const ForwardEquilibrium& forward, const EnergyEquilibrium& energy)
      : forward_(forward),
        energy_(energy),
        n_(energy.layout().size()),
        scale_(Eigen::VectorXd::Ones(n_)),
        data_(energy.make_data()),
        forward_data_(forward.make_data()),
        x_(n_),
        z_cached_(n_),
        gradient_(n_),
        constraints_(EnergyLayout::kNumConstraints),
        jacobian_(EnergyLayout::kNumConstraints, n_),
        multiplier_solver_(n_, EnergyLayout::kNumConstraints) {
    const EnergyLayout& L = energy.layout();
    for (int j = 0; j < kNumLimbs; ++j)
      scale_.segment(L.theta(j), L.np) = energy.chain(j).passive_stiffness.cwiseSqrt().cwiseInverse();
  }

  int size() const { return n_; }
  Eigen::VectorXd to_scaled(const Eigen::VectorXd& x) const { return x.cwiseQuotient(scale_); }
  Eigen::VectorXd from_scaled(const Eigen::VectorXd& z) const { return z.cwiseProduct(scale_); }
  int evaluations() const { return evaluations_; }
  bool failed() const { return failed_; }
  std::vector<IterationRecord>& history() { return history_; }
  void set_optimizer(nlopt_opt opt) { opt_ = opt; }

  // Evaluates everything at z unless z is the point of the last evaluation
  // (NLopt asks for the objective and then the constraints at one point).
  bool evaluate(const double* z) {
    const Eigen::Map<const Eigen::VectorXd> zm(z, n_);
    if (have_cache_ && zm == z_cached_) return true;
    have_cache_ = false;
    z_cached_ = zm;
    x_ = zm.cwiseProduct(scale_);
    if (!energy_.evaluate_constraints(x_, &constraints_, data_)) return false;
    energy_.constraint_jacobian(data_, &jacobian_);
    energy_.energy_gradient(x_, &gradient_);
    energy_value_ = energy_.energy(x_);
    have_cache_ = true;
    return std::isfinite(energy_value_);
  }

  // The tip wrenches at x: stationarity of the Lagrangian, A^T lambda = grad V,
  // in the least-squares sense with a rank-revealing factorisation (minimum
  // norm where A is rank-deficient, e.g. straight parallel strips). Returns
  // whether A had full rank.
  bool recover_multipliers(const Eigen::MatrixXd& A, const Eigen::VectorXd& grad, Multipliers* lambda) {
    multiplier_solver_.compute(A.transpose());
    *lambda = multiplier_solver_.solve(grad);
    return multiplier_solver_.rank() == EnergyLayout::kNumConstraints;
  }

  // The forward state (x, lambda) and its residual |r|_inf at energy variables x.
  double forward_residual(const Eigen::VectorXd& x, Eigen::VectorXd* state, bool* full_rank) {
    Multipliers lambda;
    if (!energy_.evaluate_constraints(x, nullptr, data_)) return HUGE_VAL;
    energy_.constraint_jacobian(data_, &jacobian_);
    energy_.energy_gradient(x, &gradient_);
    have_cache_ = false;
    *full_rank = recover_multipliers(jacobian_, gradient_, &lambda);
    *state = forward_state(forward_, x, lambda);
    if (!forward_.evaluate(*state, &residual_, nullptr, forward_data_)) return HUGE_VAL;
    return residual_.lpNorm<Eigen::Infinity>();
  }

  static double objective(unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<NloptEnergyProblem*>(self);
    ++p.evaluations_;
    if (!p.evaluate(z)) return p.fail();
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = p.gradient_.cwiseProduct(p.scale_);
    p.record();
    return p.energy_value_;
  }

  static void closure(unsigned m, double* c, unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<NloptEnergyProblem*>(self);
    if (!p.evaluate(z)) {
      p.fail();
      return;
    }
    Eigen::Map<Eigen::VectorXd>(c, m) = p.constraints_;
    if (grad) Eigen::Map<RowMajorMatrix>(grad, m, n) = p.jacobian_ * p.scale_.asDiagonal();
  }

 private:
  double fail() {
    failed_ = true;
    if (opt_) nlopt_force_stop(opt_);
    return HUGE_VAL;
  }

  void record() {
    IterationRecord rec;
    rec.iteration = evaluations_;
    Multipliers lambda;
    rec.minimum_norm = !recover_multipliers(jacobian_, gradient_, &lambda);
    state_ = forward_state(forward_, x_, lambda);
    rec.residual_inf = forward_.evaluate(state_, &residual_, nullptr, forward_data_)
                           ? residual_.lpNorm<Eigen::Infinity>()
                           : HUGE_VAL;
    rec.step_inf = x_prev_.size() ? (x_ - x_prev_).lpNorm<Eigen::Infinity>() : 0.0;
    x_prev_ = x_;
    history_.push_back(rec);
  }

  const ForwardEquilibrium& forward_;
  const EnergyEquilibrium& energy_;
  int n_;
  Eigen::VectorXd scale_;
  EnergyData data_;
  ForwardData forward_data_;
  Eigen::VectorXd x_, x_prev_, z_cached_, gradient_, constraints_, residual_, state_;
  Eigen::MatrixXd jacobian_;
  double energy_value_ = 0.0;
  bool have_cache_ = false;
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> multiplier_solver_;
  int evaluations_ = 0;
  bool failed_ = false;
  nlopt_opt opt_ = nullptr;
  std::vector<IterationRecord> history_;
};

class NloptBackend final : public ForwardBackend {
 public:
  NloptBackend(const ForwardBackendOptions& options, NloptMethod method) : options_(options), method_(method) {}

  std::string name() const override { return method_ == NloptMethod::kSlsqp ? "nlopt" : "nlopt-auglag"; }

  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    const auto t0 = Clock::now();
    SolveReport rep;
    rep.solver = name();
    auto finish = [&](SolveStatus s, const std::string& msg) {
      rep.status = s;
      rep.message = msg;
      rep.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
      return rep;
    };
    if (options_.max_iterations < 1) {
      std::ostringstream os;
      os << "max_iterations must be >= 1 (got " << options_.max_iterations << ")";
      return finish(SolveStatus::kInvalidOptions, os.str());
    }
    if (!(options_.residual_tolerance > 0)) {
      std::ostringstream os;
      os << "residual_tolerance must be > 0 (got " << options_.residual_tolerance << ")";
      return finish(SolveStatus::kInvalidOptions, os.str());
    }
    const double tol = options_.residual_tolerance;

    EnergyEquilibrium energy(problem.model(), problem.inputs(), problem.load());
    NloptEnergyProblem p(problem, energy);
    const int n = p.size();
    Eigen::VectorXd z = p.to_scaled(energy_variables(problem, *x));
    if (!z.allFinite()) return finish(SolveStatus::kNumericalFailure, "the start state is not finite");

    const bool slsqp = method_ == NloptMethod::kSlsqp;
    OptHandle opt(nlopt_create(slsqp ? NLOPT_LD_SLSQP : NLOPT_AUGLAG, static_cast<unsigned>(n)));
    if (!opt) return finish(SolveStatus::kNumericalFailure, "NLopt could not create the optimiser");
    p.set_optimizer(opt.get());
    const Eigen::VectorXd ctol = Eigen::VectorXd::Constant(EnergyLayout::kNumConstraints, env_or("PPCM_CTOL", 0.1) * tol);
    nlopt_set_min_objective(opt.get(), &NloptEnergyProblem::objective, &p);
    nlopt_add_equality_mconstraint(opt.get(), EnergyLayout::kNumConstraints, &NloptEnergyProblem::closure, &p,
                                   ctol.data());
    nlopt_set_xtol_rel(opt.get(), env_or("PPCM_XTOL_REL", 0));
    nlopt_set_xtol_abs1(opt.get(), env_or("PPCM_XTOL_ABS", 0));
    nlopt_set_ftol_rel(opt.get(), env_or("PPCM_FTOL_REL", 0));
    nlopt_set_ftol_abs(opt.get(), env_or("PPCM_FTOL_ABS", 0));
    nlopt_set_maxeval(opt.get(), static_cast<int>(env_or("PPCM_MAXEVAL", options_.max_iterations)));
    if (!slsqp) {
      OptHandle local(nlopt_create(static_cast<nlopt_algorithm>(env_or("PPCM_LOCAL", NLOPT_LD_LBFGS)), static_cast<unsigned>(n)));
      nlopt_set_xtol_rel(local.get(), env_or("PPCM_LXTOL_REL", 0));
      nlopt_set_xtol_abs1(local.get(), env_or("PPCM_LXTOL_ABS", 0));
      nlopt_set_ftol_rel(local.get(), env_or("PPCM_LFTOL_REL", 0));
      nlopt_set_ftol_abs(local.get(), env_or("PPCM_LFTOL_ABS", 0));
      nlopt_set_local_optimizer(opt.get(), local.get());
    }

    double f_min = 0.0;
    const nlopt_result result = nlopt_optimize(opt.get(), z.data(), &f_min);
    rep.iterations = p.evaluations();
    rep.history = std::move(p.history());

    Eigen::VectorXd state;
    bool full_rank = true;
    rep.residual_inf = p.forward_residual(p.from_scaled(z), &state, &full_rank);
    std::ostringstream os;
    os << "NLopt " << nlopt_result_to_string(result) << " after " << rep.iterations
       << " objective evaluations, |r|_inf = " << rep.residual_inf;
    if (const char* err = nlopt_get_errmsg(opt.get())) os << " (" << err << ")";
    if (p.failed()) return finish(SolveStatus::kNumericalFailure, os.str() + "; the energy form cannot be evaluated at a trial point");
    switch (result) {
      case NLOPT_SUCCESS:
      case NLOPT_STOPVAL_REACHED:
      case NLOPT_FTOL_REACHED:
      case NLOPT_XTOL_REACHED:
        if (rep.residual_inf <= tol) {
          *x = state;
          return finish(SolveStatus::kConverged, os.str());
        }
        os << " > " << tol;
        return finish(SolveStatus::kNoProgress, os.str());
      case NLOPT_MAXEVAL_REACHED:
      case NLOPT_MAXTIME_REACHED: return finish(SolveStatus::kIterationLimit, os.str());
      case NLOPT_ROUNDOFF_LIMITED: return finish(SolveStatus::kNoProgress, os.str());
      default: return finish(SolveStatus::kNumericalFailure, os.str());
    }
  }

 private:
  ForwardBackendOptions options_;
  NloptMethod method_;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_nlopt_backend(const ForwardBackendOptions& options, NloptMethod method) {
  return std::make_unique<NloptBackend>(options, method);
}

}  // namespace ppcm
