#include "ipopt_inverse.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>

#include <IpIpoptApplication.hpp>
#include <IpIpoptCalculatedQuantities.hpp>
#include <IpOptionsList.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include "ipopt_common.hpp"

namespace ppcm {

std::vector<std::pair<int, int>> ipopt_inverse_jacobian_structure(const InverseLayout& L) {
  const ForwardLayout FL{L.np};
  const int np = L.np;
  std::vector<std::pair<int, int>> entries;
  entries.reserve(kNumLimbs * (3 * (2 + np) + 5 * np + np * (np + 1) / 2) + 9);
  for (int j = 0; j < kNumLimbs; ++j) {
    // The closure of limb j: its tip frame (inputs, joints) against the
    // clamp frame at the given pose; no wrench enters it.
    for (int r = 0; r < 3; ++r) {
      const int row = FL.closure_row(j) + r;
      for (int c = 0; c < 2; ++c) entries.emplace_back(row, L.inputs() + 2 * j + c);
      for (int i = 0; i < np; ++i) entries.emplace_back(row, L.theta(j) + i);
    }
    // Joint i's torque K_p theta_i - J_i^T F: J_i moves with the joints
    // before it only, so theta_j's block is lower triangular.
    for (int i = 0; i < np; ++i) {
      const int row = FL.joint_row(j) + i;
      for (int c = 0; c < 2; ++c) entries.emplace_back(row, L.inputs() + 2 * j + c);
      for (int k = 0; k <= i; ++k) entries.emplace_back(row, L.theta(j) + k);
      for (int c = 0; c < 3; ++c) entries.emplace_back(row, L.wrench(j) + c);
    }
  }
  // F_e(pose) - F_1 - F_2 - F_3: the pose is given, so only the -I blocks.
  for (int j = 0; j < kNumLimbs; ++j)
    for (int c = 0; c < 3; ++c) entries.emplace_back(FL.platform_row() + c, L.wrench(j) + c);
  return entries;
}

namespace {

using Clock = std::chrono::steady_clock;
using Ipopt::Index;
using Ipopt::Number;

// Typical magnitudes of the unknowns and of the constraint rows (see the
// header): Ipopt works on y ./ unknown and r ./ row.
struct Scaling {
  Eigen::VectorXd unknown, row;
};

Scaling typical_magnitudes(const InverseEquilibrium& problem) {
  const InverseLayout& L = problem.layout();
  const ForwardLayout FL{L.np};
  const double l = characteristic_length(problem.model());
  double EI = 0.0;
  for (const auto& strip : problem.model().strips) EI += strip.bending_stiffness() / kNumLimbs;
  Scaling s;
  s.unknown.resize(L.size());
  s.row.resize(L.num_constraints());
  for (int j = 0; j < kNumLimbs; ++j) {
    s.unknown.segment<2>(2 * j) << l, 1.0;
    s.unknown.segment(L.theta(j), L.np).setConstant(0.1);
    s.unknown.segment<3>(L.wrench(j)) << 1.0, 1.0, l;
    s.row.segment<3>(FL.closure_row(j)) << l, l, 1.0;
    s.row.segment(FL.joint_row(j), L.np).setConstant(EI / l);
  }
  s.row.segment<3>(FL.platform_row()) << 1.0, 1.0, l;
  return s;
}

// Ipopt's view of the inverse problem. Keeps the best feasible point
// within the bounds among the points it is asked to evaluate (Ipopt asks
// for f and the constraints at every trial point).
class InverseTnlp final : public Ipopt::TNLP {
 public:
  InverseTnlp(const InverseEquilibrium& problem, const InverseObjective& objective, const Eigen::VectorXd& y0,
              const Scaling& scaling, double objective_scaling, double tolerance, bool stop_when_feasible,
              int max_iterations)
      : problem_(problem),
        objective_(objective),
        n_(problem.layout().size()),
        m_(problem.layout().num_constraints()),
        structure_(ipopt_inverse_jacobian_structure(problem.layout())),
        scaling_(scaling),
        objective_scaling_(objective_scaling),
        tolerance_(tolerance),
        stop_when_feasible_(stop_when_feasible),
        data_(problem.make_data()),
        y0_(y0),
        y_(n_),
        f_point_(n_),
        gradient_point_(n_),
        gradient_(n_),
        c_point_(n_),
        c_(m_),
        jacobian_(m_, n_),
        best_y_(y0) {
    problem.bounds(&lower_, &upper_);
    history_.reserve(max_iterations + 1);
  }

  bool within_bounds(const Eigen::VectorXd& y) const {
    return (y.array() >= lower_.array()).all() && (y.array() <= upper_.array()).all();
  }
  // Offers y (objective f, |r|_inf = r) as the best feasible point.
  void offer(const Eigen::VectorXd& y, double f, double r) {
    if (std::isfinite(f) && r <= tolerance_ && f < best_value_ && within_bounds(y)) {
      best_value_ = f;
      best_y_ = y;
    }
  }
  bool has_best() const { return best_value_ < HUGE_VAL; }
  double best_value() const { return best_value_; }
  const Eigen::VectorXd& best_y() const { return best_y_; }
  int failed_objective_evaluations() const { return failed_objective_evaluations_; }
  bool stopped_feasible() const { return stopped_feasible_; }
  bool has_solution() const { return has_solution_; }
  const Eigen::VectorXd& solution() const { return solution_; }
  std::vector<IterationRecord>& history() { return history_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = n_;
    m = m_;
    nnz_jac_g = static_cast<Index>(structure_.size());
    nnz_h_lag = 0;  // limited-memory quasi-Newton: no Hessian asked for
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    // Beyond +-1e19 (nlp_lower/upper_bound_inf) Ipopt sees no bound.
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::isfinite(lower_(i)) ? lower_(i) : -2e19;
      x_u[i] = std::isfinite(upper_(i)) ? upper_(i) : 2e19;
    }
    std::fill(g_l, g_l + m, 0.0);
    std::fill(g_u, g_u + m, 0.0);
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    if (init_x) Eigen::Map<Eigen::VectorXd>(x, n) = y0_;
    return true;
  }

  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling,
                              bool& use_g_scaling, Index m, Number* g_scaling) override {
    obj_scaling = objective_scaling_;
    use_x_scaling = true;
    use_g_scaling = true;
    Eigen::Map<Eigen::VectorXd>(x_scaling, n) = scaling_.unknown.cwiseInverse();
    Eigen::Map<Eigen::VectorXd>(g_scaling, m) = scaling_.row.cwiseInverse();
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& f) override {
    if (!value_at(n, x)) return false;
    f = f_value_;
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad) override {
    load(n, x);
    if (!(gradient_valid_ && gradient_point_ == y_)) {
      double f = HUGE_VAL;
      gradient_point_ = y_;
      gradient_valid_ = objective_.evaluate(problem_, y_, &f, &gradient_) && std::isfinite(f) && gradient_.allFinite();
      if (!gradient_valid_) ++failed_objective_evaluations_;
    }
    if (!gradient_valid_) return false;
    Eigen::Map<Eigen::VectorXd>(grad, n) = gradient_;
    return true;
  }

  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    load(n, x);
    if (!constraints_at(/*jacobian=*/false)) return false;
    Eigen::Map<Eigen::VectorXd>(g, m) = c_;
    return true;
  }

  bool eval_jac_g(Index n, const Number* x, bool, Index, Index nele_jac, Index* rows, Index* cols,
                  Number* values) override {
    if (values == nullptr) {
      for (Index k = 0; k < nele_jac; ++k) rows[k] = structure_[k].first, cols[k] = structure_[k].second;
      return true;
    }
    load(n, x);
    if (!constraints_at(/*jacobian=*/true)) return false;
    for (Index k = 0; k < nele_jac; ++k) values[k] = jacobian_(structure_[k].first, structure_[k].second);
    return true;
  }

  // Never called: hessian_approximation is limited-memory.
  bool eval_h(Index, const Number*, bool, Number, Index, const Number*, bool, Index, Index*, Index*,
              Number*) override {
    return false;
  }

  // One record per iteration after the start. Ipopt 3.11's inf_pr is that
  // of its scaled problem: the record holds the unscaled constraint
  // violation, |r|_inf of the iterate (inf_pr in the restoration phase,
  // whose quantities are those of the restoration problem). step_inf is
  // the accepted step's max-norm in Ipopt's scaled unknowns.
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Index iter, Number, Number inf_pr, Number, Number,
                             Number d_norm, Number, Number, Number alpha_pr, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities* ip_cq) override {
    if (iter > 0) {
      IterationRecord rec;
      rec.iteration = iter;
      rec.residual_inf = mode == Ipopt::RegularMode && ip_cq != nullptr
                             ? ip_cq->unscaled_curr_nlp_constraint_violation(Ipopt::NORM_MAX)
                             : inf_pr;
      rec.step_inf = alpha_pr * d_norm;
      rec.step_fraction = alpha_pr;
      history_.push_back(rec);
    }
    if (stop_when_feasible_ && has_best()) {
      stopped_feasible_ = true;
      return false;  // User_Requested_Stop
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    solution_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    has_solution_ = true;
  }

 private:
  void load(Index n, const Number* x) { y_ = Eigen::Map<const Eigen::VectorXd>(x, n); }

  // f at x (cached per point); the line search asks for f alone, so the
  // gradient is left to eval_grad_f (for the stiffness objectives it costs
  // a second KKT solve per direction).
  bool value_at(Index n, const Number* x) {
    load(n, x);
    if (f_evaluated_ && f_point_ == y_) return f_valid_;
    f_point_ = y_;
    f_evaluated_ = true;
    double f = HUGE_VAL;
    f_valid_ = objective_.evaluate(problem_, y_, &f, nullptr) && std::isfinite(f);
    if (!f_valid_) ++failed_objective_evaluations_;
    f_value_ = f;
    offer_if_both_known();
    return f_valid_;
  }

  // The constraints (and, if asked, their Jacobian) at y_, unless c_ and
  // jacobian_ already hold them.
  bool constraints_at(bool jacobian) {
    if (c_evaluated_ && c_point_ == y_ && (!jacobian || jacobian_valid_)) return c_valid_;
    c_point_ = y_;
    c_evaluated_ = true;
    c_valid_ = problem_.evaluate(y_, &c_, jacobian ? &jacobian_ : nullptr, data_) && c_.allFinite() &&
               (!jacobian || jacobian_.allFinite());
    jacobian_valid_ = jacobian && c_valid_;
    c_inf_ = c_valid_ ? c_.lpNorm<Eigen::Infinity>() : HUGE_VAL;
    offer_if_both_known();
    return c_valid_;
  }

  void offer_if_both_known() {
    if (f_evaluated_ && f_valid_ && c_evaluated_ && c_valid_ && f_point_ == c_point_) offer(y_, f_value_, c_inf_);
  }

  const InverseEquilibrium& problem_;
  const InverseObjective& objective_;
  const Index n_, m_;
  const std::vector<std::pair<int, int>> structure_;
  const Scaling scaling_;
  const double objective_scaling_;
  const double tolerance_;
  const bool stop_when_feasible_;
  ForwardData data_;
  Eigen::VectorXd lower_, upper_;
  const Eigen::VectorXd y0_;
  Eigen::VectorXd y_;  // the point of the current callback
  // objective value, gradient, constraints: the point each belongs to
  Eigen::VectorXd f_point_;
  bool f_evaluated_ = false, f_valid_ = false;
  double f_value_ = HUGE_VAL;
  Eigen::VectorXd gradient_point_, gradient_;
  bool gradient_valid_ = false;
  Eigen::VectorXd c_point_, c_;
  Eigen::MatrixXd jacobian_;
  bool c_evaluated_ = false, c_valid_ = false, jacobian_valid_ = false;
  double c_inf_ = HUGE_VAL;
  int failed_objective_evaluations_ = 0;
  double best_value_ = HUGE_VAL;
  Eigen::VectorXd best_y_;
  bool stopped_feasible_ = false;
  bool has_solution_ = false;
  Eigen::VectorXd solution_;
  std::vector<IterationRecord> history_;
};

class IpoptInverse final : public InverseBackend {
 public:
  explicit IpoptInverse(const InverseBackendOptions& options) : options_(options) {}
  std::string name() const override { return "ipopt"; }
  bool supports(const InverseObjective&) const override { return true; }
  SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y) override;

 private:
  bool initialize();

  InverseBackendOptions options_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
};

// One application per backend, set up on first use and reused by every
// solve.
bool IpoptInverse::initialize() {
  if (Ipopt::IsValid(app_)) return true;
  app_ = ipopt_detail::new_silent_application();
  if (!Ipopt::IsValid(app_)) return false;
  Ipopt::OptionsList& o = *app_->Options();
  const double tol = options_.constraint_tolerance;
  // The exact Lagrangian Hessian would need the second derivatives of the
  // constraint Jacobian (third derivatives of the kinematics, fourth for the
  // stiffness objectives): L-BFGS instead.
  bool ok = o.SetStringValue("hessian_approximation", "limited-memory") &&
            // The L-BFGS term as extra rows of one augmented system rather than
            // 2 x history extra solves per iteration (Sherman-Morrison): on
            // these small systems the per-call cost of MUMPS dominates, and
            // this ran 1.5x faster at the same iteration counts.
            o.SetStringValue("limited_memory_aug_solver", "extended") &&
            // From a feasible start the monotone barrier update took as many
            // iterations as the adaptive one without its extra solves.
            o.SetStringValue("mu_strategy", "monotone") &&
            // No residual check / iterative refinement of each step: MUMPS'
            // factorisation is accurate here, and the final point is judged by
            // our own tests anyway. Measured over 65 solves (7 poses, 2 loads,
            // 5 objectives): 15 % less time per iteration, the same iteration
            // counts where both converged, and one failure fewer.
            o.SetStringValue("fast_step_computation", "yes") &&
            o.SetStringValue("nlp_scaling_method", "user-scaling") &&
            // Stationarity relative to the start gradient (objective scaling),
            // Ipopt's default 1e-8: `nearest` then agrees with the Gauss-Newton
            // backend to 1e-13 in the objective and 2e-8 in the inputs; 1e-7
            // saved under 3 % of the iterations and let the objective drift
            // by 1e-10 (Ipopt relaxes the test where the multipliers are large).
            o.SetNumericValue("tol", 1e-8) &&
            // Ipopt's constraint violation is |r|_inf, unscaled: the same
            // test as ours, with a margin.
            o.SetNumericValue("constr_viol_tol", 0.5 * tol) &&
            o.SetNumericValue("acceptable_constr_viol_tol", 0.5 * tol) &&
            // The limits are hard: no relaxation, so every iterate is within them.
            o.SetNumericValue("bound_relax_factor", 0.0) &&
            // MUMPS' extra workspace (default 1000 %): allocating and touching it
            // on every factorisation was a third of the time on these small
            // systems; Ipopt enlarges it and refactorises if it runs short.
            o.SetIntegerValue("mumps_mem_percent", 5);
  ok = ok && ipopt_detail::initialize_without_option_file(*app_);
  if (!ok) app_ = nullptr;
  return ok;
}

SolveReport IpoptInverse::solve(const InverseEquilibrium& problem, const InverseObjective& objective,
                                Eigen::VectorXd* y) {
  const auto t0 = Clock::now();
  SolveReport rep;
  rep.solver = name();
  const ReportCloser finish(rep, t0);
  std::ostringstream os;
  if (std::string bad; !options_.validate(&bad)) os << bad;
  else if (y->size() != problem.layout().size())
    os << "the start has " << y->size() << " unknowns, the problem " << problem.layout().size();
  if (!os.str().empty()) return finish(SolveStatus::kInvalidOptions, os.str());
  if (!y->allFinite()) return finish(SolveStatus::kNumericalFailure, "the start is not finite");
  if (!initialize()) return finish(SolveStatus::kInvalidOptions, "Ipopt refused the options");

  // The start: its objective (and gradient, for the objective's scaling)
  // and whether it is feasible.
  const Scaling scaling = typical_magnitudes(problem);
  ForwardData data = problem.make_data();
  Eigen::VectorXd r, g;
  double f0 = HUGE_VAL;
  if (!objective.evaluate(problem, *y, &f0, &g) || !std::isfinite(f0) || !g.allFinite())
    return finish(SolveStatus::kNumericalFailure,
                  "the objective '" + objective.name() + "' cannot be evaluated at the start");
  const bool start_evaluated = problem.evaluate(*y, &r, nullptr, data) && r.allFinite();
  const double r0 = start_evaluated ? r.lpNorm<Eigen::Infinity>() : HUGE_VAL;
  // Ipopt's stationarity test relative to the start gradient in Ipopt's
  // units; a start gradient at round-off (the start is the unconstrained
  // minimum) keeps the objective as it is.
  const double g0 = g.cwiseProduct(scaling.unknown).lpNorm<Eigen::Infinity>();
  const double objective_scaling = g0 > 1e-12 ? 1.0 / g0 : 1.0;

  InverseTnlp* raw = new InverseTnlp(problem, objective, *y, scaling, objective_scaling, options_.constraint_tolerance,
                                     options_.stop_when_feasible, options_.max_iterations);
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp = raw;
  raw->offer(*y, f0, r0);
  if (options_.stop_when_feasible && raw->has_best()) {
    rep.residual_inf = r0;
    return finish(SolveStatus::kConverged, "feasible at the start");
  }

  Ipopt::OptionsList& o = *app_->Options();
  o.SetIntegerValue("max_iter", options_.max_iterations);
  const Ipopt::ApplicationReturnStatus status = ipopt_detail::optimize_serialised(*app_, tnlp);
  const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app_->Statistics();
  rep.history = std::move(raw->history());
  rep.iterations = Ipopt::IsValid(stats) ? stats->IterationCount() : static_cast<int>(rep.history.size());

  // Ipopt's final point, judged by our own tests.
  const char* const code = ipopt_detail::status_name(status);
  bool evaluated = false, in_bounds = false;
  double r_inf = HUGE_VAL, f = HUGE_VAL;
  if (raw->has_solution()) {
    const Eigen::VectorXd& yf = raw->solution();
    evaluated = problem.evaluate(yf, &r, nullptr, data) && r.allFinite() &&
                objective.evaluate(problem, yf, &f, nullptr) && std::isfinite(f);
    if (evaluated) r_inf = r.lpNorm<Eigen::Infinity>();
    in_bounds = raw->within_bounds(yf);
    if (evaluated) raw->offer(yf, f, r_inf);
  }
  const bool feasible = evaluated && r_inf <= options_.constraint_tolerance;
  const auto iterations = [&] { os << rep.iterations << " iteration" << (rep.iterations == 1 ? "" : "s"); };

  if (raw->stopped_feasible()) {
    *y = raw->best_y();
    problem.evaluate(*y, &r, nullptr, data);
    rep.residual_inf = r.lpNorm<Eigen::Infinity>();
    os << "feasible after ";
    iterations();
    return finish(SolveStatus::kConverged, os.str());
  }
  if (ipopt_detail::succeeded(status) && feasible && in_bounds) {
    *y = raw->solution();
    rep.residual_inf = r_inf;
    os << "converged (" << code << ") in ";
    iterations();
    os << ", objective " << f << ", |r|_inf = " << r_inf;
    return finish(SolveStatus::kConverged, os.str());
  }

  // Ipopt's success at a point that fails our tests is no progress of ours.
  const SolveStatus failed =
      ipopt_detail::succeeded(status) ? SolveStatus::kNoProgress : ipopt_detail::failure_status(status);
  os << "Ipopt ended with " << code << " after ";
  iterations();
  if (!raw->has_solution()) os << " without returning a point";
  else if (!evaluated) os << "; the constraints or the objective cannot be evaluated at its last point";
  else if (!feasible) os << "; |r|_inf = " << r_inf << " > " << options_.constraint_tolerance << " at its last point";
  else if (!in_bounds) os << "; its last point is outside the input limits";
  if (raw->failed_objective_evaluations() > 0)
    os << "; the objective failed at " << raw->failed_objective_evaluations() << " trial point(s)";
  if (raw->has_best()) {
    *y = raw->best_y();
    os << "; returning the best feasible point met (objective " << raw->best_value() << ")";
  } else if (raw->has_solution()) {
    *y = raw->solution();
    os << "; no feasible point within the limits was met";
  } else {
    os << "; the start is returned";
  }
  rep.residual_inf = problem.evaluate(*y, &r, nullptr, data) && r.allFinite() ? r.lpNorm<Eigen::Infinity>() : HUGE_VAL;
  return finish(failed, os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_ipopt_inverse_backend(const InverseBackendOptions& options) {
  return std::make_unique<IpoptInverse>(options);
}

}  // namespace ppcm
