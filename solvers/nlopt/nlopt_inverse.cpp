#include "nlopt_inverse.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/QR>

#include "../newton/inverse_newton.hpp"
#include "nlopt_handle.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {
namespace {

using Clock = std::chrono::steady_clock;
using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using nlopt_detail::OptHandle;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// y = s .* z (see the header): q in l, psi in rad, each joint in 1/sqrt(k);
// a tip force in 2 sqrt(k)/L and a moment in sqrt(k) (k of the limb's first
// joint), so that a unit step of any of them changes the joint torques
// alike (moment arms ~ L/2).
Eigen::VectorXd unknown_scale(const InverseEquilibrium& problem) {
  const InverseLayout& L = problem.layout();
  const double l = characteristic_length(problem.model());
  Eigen::VectorXd s(L.size());
  for (int j = 0; j < kNumLimbs; ++j) {
    const LimbChain& chain = problem.forward().chain(j);
    const double sqrt_k = std::sqrt(chain.passive_stiffness(0));
    s(2 * j) = l;
    s(2 * j + 1) = 1.0;
    s.segment(L.theta(j), L.np) = chain.passive_stiffness.cwiseSqrt().cwiseInverse();
    s.segment<3>(L.wrench(j)) << 2 * sqrt_k / chain.strip_length, 2 * sqrt_k / chain.strip_length, sqrt_k;
  }
  return s;
}

// The inverse problem as NLopt sees it, in z. Tracks the best feasible point
// within the bounds among the evaluated ones (NLopt evaluates the objective
// and then the constraints at each point).
class SlsqpInverseProblem {
 public:
  SlsqpInverseProblem(const InverseEquilibrium& problem, const InverseObjective& objective, double tolerance,
                      bool stop_when_feasible)
      : problem_(problem),
        objective_(objective),
        n_(problem.layout().size()),
        m_(problem.layout().num_constraints()),
        tolerance_(tolerance),
        stop_when_feasible_(stop_when_feasible),
        scale_(unknown_scale(problem)),
        data_(problem.make_data()),
        y_(n_),
        y_prev_(n_),
        z_last_(n_),
        gradient_(n_),
        residual_(m_),
        jacobian_(m_, n_),
        best_y_(n_) {
    problem.bounds(&lower_, &upper_);
  }

  int size() const { return n_; }
  int num_constraints() const { return m_; }
  const Eigen::VectorXd& scale() const { return scale_; }
  Eigen::VectorXd lower_z() const { return lower_.cwiseQuotient(scale_); }
  Eigen::VectorXd upper_z() const { return upper_.cwiseQuotient(scale_); }
  void attach(nlopt_opt opt) { opt_ = opt; }

  int evaluations() const { return evaluations_; }
  int failed_evaluations() const { return failed_evaluations_; }
  bool stopped_feasible() const { return stopped_feasible_; }
  bool has_best() const { return best_value_ < HUGE_VAL; }
  double best_value() const { return best_value_; }
  const Eigen::VectorXd& best_y() const { return best_y_; }
  std::vector<IterationRecord>& history() { return history_; }

  bool within_bounds(const Eigen::VectorXd& y) const {
    return (y.array() >= lower_.array()).all() && (y.array() <= upper_.array()).all();
  }
  // Offers y (with objective value f and residual norm r) as the best point.
  void offer(const Eigen::VectorXd& y, double f, double r) {
    if (std::isfinite(f) && r <= tolerance_ && f < best_value_ && within_bounds(y)) {
      best_value_ = f;
      best_y_ = y;
    }
  }

  static double objective(unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<SlsqpInverseProblem*>(self);
    const Eigen::Map<const Eigen::VectorXd> zm(z, n);
    ++p.evaluations_;
    p.z_last_ = zm;
    p.y_ = zm.cwiseProduct(p.scale_);
    double f = HUGE_VAL;
    // A value it cannot give (a stiffness objective at a singular
    // configuration) is +inf to SLSQP: its line search then backtracks.
    if (!p.objective_.evaluate(p.problem_, p.y_, &f, grad ? &p.gradient_ : nullptr) || !std::isfinite(f) ||
        (grad && !p.gradient_.allFinite())) {
      ++p.failed_evaluations_;
      p.f_last_ = HUGE_VAL;
      return HUGE_VAL;
    }
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = p.gradient_.cwiseProduct(p.scale_);
    p.f_last_ = f;
    return f;
  }

  static void constraints(unsigned m, double* c, unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<SlsqpInverseProblem*>(self);
    const Eigen::Map<const Eigen::VectorXd> zm(z, n);
    if (zm != p.z_last_) {  // not the point of the last objective evaluation
      p.z_last_ = zm;
      p.y_ = zm.cwiseProduct(p.scale_);
      p.f_last_ = HUGE_VAL;
    }
    Eigen::Map<Eigen::VectorXd> cm(c, m);
    if (!p.problem_.evaluate(p.y_, &p.residual_, grad ? &p.jacobian_ : nullptr, p.data_) || !p.residual_.allFinite()) {
      cm.setConstant(HUGE_VAL);
      if (grad) Eigen::Map<RowMajorMatrix>(grad, m, n).setZero();
      p.record(HUGE_VAL);
      return;
    }
    cm = p.residual_;
    if (grad) Eigen::Map<RowMajorMatrix>(grad, m, n) = p.jacobian_ * p.scale_.asDiagonal();
    const double r = p.residual_.lpNorm<Eigen::Infinity>();
    p.record(r);
    p.offer(p.y_, p.f_last_, r);
    if (p.stop_when_feasible_ && r <= p.tolerance_ && p.within_bounds(p.y_) && p.opt_) {
      p.stopped_feasible_ = true;
      nlopt_force_stop(p.opt_);
    }
  }

 private:
  void record(double r) {
    IterationRecord rec;
    rec.iteration = evaluations_;
    rec.residual_inf = r;
    rec.step_inf = history_.empty() ? 0.0 : (y_ - y_prev_).lpNorm<Eigen::Infinity>();
    y_prev_ = y_;
    history_.push_back(rec);
  }

  const InverseEquilibrium& problem_;
  const InverseObjective& objective_;
  const int n_, m_;
  const double tolerance_;
  const bool stop_when_feasible_;
  Eigen::VectorXd scale_, lower_, upper_;
  ForwardData data_;
  Eigen::VectorXd y_, y_prev_, z_last_, gradient_, residual_;
  Eigen::MatrixXd jacobian_;
  double f_last_ = HUGE_VAL;
  nlopt_opt opt_ = nullptr;
  int evaluations_ = 0;
  int failed_evaluations_ = 0;
  bool stopped_feasible_ = false;
  double best_value_ = HUGE_VAL;
  Eigen::VectorXd best_y_;
  std::vector<IterationRecord> history_;
};

// First-order optimality at y in z: the objective gradient g less its
// least-squares part in the span of the constraint gradients and of the
// active bounds' normals (the projected gradient), and whether the active
// bounds' multipliers have the sign of a minimum. Passed when the projected
// gradient is below `relative` times the larger of |g|_inf here and at the
// start (so that an objective whose minimum is 0, with g -> 0, can pass),
// plus kAbsoluteStationarity.
struct Stationarity {
  double projected_gradient = HUGE_VAL;  // |g - A^T (lambda, mu)|_inf
  double gradient = 0.0;                 // |g|_inf
  double threshold = 0.0;
  int active_bounds = 0;
  bool bound_signs = true;
  bool passed() const { return bound_signs && projected_gradient <= threshold; }
};

// Rounding noise of a gradient in z at an attained minimum 0 (f changes by
// 1e-12 per unit of z: nothing any objective resolves).
constexpr double kAbsoluteStationarity = 1e-12;

Stationarity stationarity(const Eigen::MatrixXd& jacobian_z, const Eigen::VectorXd& gradient_z,
                          const Eigen::VectorXd& z, const Eigen::VectorXd& lower_z, const Eigen::VectorXd& upper_z,
                          double start_gradient, double relative) {
  Stationarity s;
  s.gradient = gradient_z.lpNorm<Eigen::Infinity>();
  s.threshold = relative * std::max(s.gradient, start_gradient) + kAbsoluteStationarity;
  // A bound is active where z sits on it to round-off (SLSQP ends on it).
  const auto on = [&](double v, double b) { return std::isfinite(b) && std::abs(v - b) <= 1e-12 * (1 + std::abs(b)); };
  std::vector<std::pair<int, double>> active;  // index, +1 lower / -1 upper
  for (int i = 0; i < z.size(); ++i) {
    if (on(z(i), lower_z(i))) active.emplace_back(i, 1.0);
    else if (on(z(i), upper_z(i))) active.emplace_back(i, -1.0);
  }
  s.active_bounds = static_cast<int>(active.size());
  const int m = static_cast<int>(jacobian_z.rows());
  Eigen::MatrixXd A(z.size(), m + s.active_bounds);
  A.leftCols(m) = jacobian_z.transpose();
  A.rightCols(s.active_bounds).setZero();
  for (int k = 0; k < s.active_bounds; ++k) A(active[k].first, m + k) = 1.0;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::VectorXd multipliers = qr.solve(gradient_z);
  s.projected_gradient = (gradient_z - A * multipliers).lpNorm<Eigen::Infinity>();
  // At a lower bound g = ... + mu e_i with mu >= 0 (moving inwards must not
  // decrease f); at an upper bound mu <= 0.
  for (int k = 0; k < s.active_bounds; ++k)
    s.bound_signs = s.bound_signs && active[k].second * multipliers(m + k) >= -s.threshold;
  return s;
}

bool nlopt_ended_by_its_tests(nlopt_result r) {
  return r == NLOPT_SUCCESS || r == NLOPT_XTOL_REACHED || r == NLOPT_FTOL_REACHED || r == NLOPT_ROUNDOFF_LIMITED;
}

// One SLSQP run from *y (backend `nlopt`); *value is the objective at the
// returned *y (+inf if it cannot be evaluated there).
SolveReport solve_slsqp(const InverseEquilibrium& problem, const InverseObjective& objective,
                        const InverseBackendOptions& options, Eigen::VectorXd* y, double* value) {
  const auto t0 = Clock::now();
  SolveReport rep;
  rep.solver = "nlopt";
  *value = HUGE_VAL;
  const ReportCloser finish(rep, t0);
  std::ostringstream why;
  if (std::string bad; !options.validate(&bad)) why << bad;
  else if (y->size() != problem.layout().size())
    why << "the start has " << y->size() << " unknowns, the problem " << problem.layout().size();
  if (!why.str().empty()) return finish(SolveStatus::kInvalidOptions, why.str());
  if (!y->allFinite()) return finish(SolveStatus::kNumericalFailure, "the start is not finite");

  const double tol = options.constraint_tolerance;
  SlsqpInverseProblem p(problem, objective, tol, options.stop_when_feasible);
  const int n = p.size(), m = p.num_constraints();
  const Eigen::VectorXd& s = p.scale();
  const Eigen::VectorXd lower_z = p.lower_z(), upper_z = p.upper_z();
  // NLopt refuses a start outside the bounds: the inputs are clamped into
  // the limits (SLSQP then restores the equilibrium from there).
  Eigen::VectorXd z = y->cwiseQuotient(s).cwiseMax(lower_z).cwiseMin(upper_z);
  Eigen::VectorXd r(m), g(n);
  Eigen::MatrixXd J(m, n);
  ForwardData data = problem.make_data();
  double start_gradient = 0.0;  // |grad_z f|_inf at the start
  {
    const Eigen::VectorXd y0 = z.cwiseProduct(s);
    double f0 = 0.0;
    if (!objective.evaluate(problem, y0, &f0, &g) || !std::isfinite(f0) || !g.allFinite())
      return finish(SolveStatus::kNumericalFailure,
                    "the objective '" + objective.name() + "' cannot be evaluated at the start");
    if (problem.evaluate(y0, &r, nullptr, data) && r.allFinite()) p.offer(y0, f0, r.lpNorm<Eigen::Infinity>());
    start_gradient = g.cwiseProduct(s).lpNorm<Eigen::Infinity>();
  }

  OptHandle opt(nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(n)));
  if (!opt) return finish(SolveStatus::kNumericalFailure, "NLopt could not create the optimiser");
  p.attach(opt.get());
  const Eigen::VectorXd constraint_tol = Eigen::VectorXd::Constant(m, tol);
  const Eigen::VectorXd step_tol = Eigen::VectorXd::Constant(n, kNloptInverseStepTolerance);
  nlopt_result setup = nlopt_set_min_objective(opt.get(), &SlsqpInverseProblem::objective, &p);
  if (setup > 0)
    setup = nlopt_add_equality_mconstraint(opt.get(), static_cast<unsigned>(m), &SlsqpInverseProblem::constraints, &p,
                                           constraint_tol.data());
  if (setup > 0) setup = nlopt_set_lower_bounds(opt.get(), lower_z.data());
  if (setup > 0) setup = nlopt_set_upper_bounds(opt.get(), upper_z.data());
  if (setup > 0) setup = nlopt_set_xtol_abs(opt.get(), step_tol.data());
  if (setup <= 0) return finish(SolveStatus::kInvalidOptions, nlopt_detail::refused_setup_message(opt.get(), setup));

  // The point NLopt returns (its best feasible one), made feasible to our
  // tolerance if it misses by a little (minimum-norm steps in z), and
  // judged: feasibility, bounds, stationarity.
  Eigen::VectorXd yf;
  bool evaluated = false, has_value = false, feasible = false, in_bounds = false;
  double r_inf = HUGE_VAL, f = HUGE_VAL;
  Stationarity kkt;
  const auto judge = [&] {
    yf = z.cwiseProduct(s);
    evaluated = problem.evaluate(yf, &r, &J, data) && r.allFinite();
    r_inf = evaluated ? r.lpNorm<Eigen::Infinity>() : HUGE_VAL;
    for (int k = 0; k < 3 && evaluated && r_inf > tol && r_inf < 1e3 * tol; ++k) {
      const Eigen::MatrixXd Jz = J * s.asDiagonal();
      z -= Jz.completeOrthogonalDecomposition().solve(r);
      z = z.cwiseMax(lower_z).cwiseMin(upper_z);
      yf = z.cwiseProduct(s);
      evaluated = problem.evaluate(yf, &r, &J, data) && r.allFinite();
      r_inf = evaluated ? r.lpNorm<Eigen::Infinity>() : HUGE_VAL;
    }
    f = HUGE_VAL;
    has_value = evaluated && objective.evaluate(problem, yf, &f, &g) && std::isfinite(f) && g.allFinite();
    feasible = r_inf <= tol;
    in_bounds = p.within_bounds(yf);
    kkt = Stationarity();
    if (has_value) {
      kkt = stationarity(J * s.asDiagonal(), g.cwiseProduct(s), z, lower_z, upper_z, start_gradient,
                         kNloptInverseStationarityTolerance);
      p.offer(yf, f, r_inf);
    }
  };
  // SLSQP can end on its step test (XTOL_REACHED) short of stationarity:
  // its line search shrinks the step to nothing when the quasi-Newton
  // Hessian has gone bad. A restart from that point (identity Hessian again)
  // continues; at most kSlsqpRuns runs within the evaluation budget.
  constexpr int kSlsqpRuns = 4;
  nlopt_result result = NLOPT_FAILURE;
  int runs = 0;
  while (true) {
    ++runs;
    nlopt_set_maxeval(opt.get(), options.max_iterations - p.evaluations());
    double f_min = 0.0;
    result = nlopt_optimize(opt.get(), z.data(), &f_min);
    judge();
    const bool restart = !p.stopped_feasible() && nlopt_ended_by_its_tests(result) && has_value && !kkt.passed() &&
                         runs < kSlsqpRuns && p.evaluations() < options.max_iterations;
    if (!restart) break;
  }
  rep.iterations = p.evaluations();
  rep.history = std::move(p.history());

  const char* const code = nlopt_result_to_string(result);
  std::ostringstream os;
  const auto evaluations = [&] {
    os << rep.iterations << " objective evaluation" << (rep.iterations == 1 ? "" : "s");
    if (runs > 1) os << " (" << runs - 1 << " restart" << (runs > 2 ? "s" : "") << ")";
  };
  if (p.stopped_feasible() && p.has_best()) {
    *y = p.best_y();
    *value = p.best_value();
    problem.evaluate(*y, &r, nullptr, data);
    rep.residual_inf = r.lpNorm<Eigen::Infinity>();
    os << "feasible after ";
    evaluations();
    return finish(SolveStatus::kConverged, os.str());
  }
  const bool optimal = has_value && kkt.passed();
  if (feasible && in_bounds && optimal && nlopt_ended_by_its_tests(result)) {
    *y = yf;
    *value = f;
    rep.residual_inf = r_inf;
    os << "converged (" << code << ") in ";
    evaluations();
    os << ", objective " << f << ", |r|_inf = " << r_inf << ", projected gradient " << kkt.projected_gradient
       << " <= " << kkt.threshold;
    if (kkt.active_bounds > 0) os << ", " << kkt.active_bounds << " input(s) at a limit";
    return finish(SolveStatus::kConverged, os.str());
  }

  SolveStatus status = SolveStatus::kNoProgress;
  os << "SLSQP ended with " << code << " after ";
  evaluations();
  if (result == NLOPT_MAXEVAL_REACHED) status = SolveStatus::kIterationLimit;
  else if (!nlopt_ended_by_its_tests(result)) {
    status = SolveStatus::kNumericalFailure;
    if (const char* err = nlopt_get_errmsg(opt.get())) os << " (" << err << ")";
  }
  if (!evaluated) os << "; the constraints cannot be evaluated at its last point";
  else if (!feasible) os << "; |r|_inf = " << r_inf << " > " << tol;
  else if (!in_bounds) os << "; its last point is outside the input limits";
  else if (!has_value) os << "; the objective cannot be evaluated at its last point";
  else if (!kkt.passed())
    os << "; not stationary: projected gradient " << kkt.projected_gradient << " > " << kkt.threshold
       << (kkt.bound_signs ? "" : ", a limit's multiplier has the wrong sign");
  if (p.failed_evaluations() > 0) os << "; the objective failed at " << p.failed_evaluations() << " trial point(s)";
  if (p.has_best()) {
    *y = p.best_y();
    *value = p.best_value();
    os << "; returning the best feasible point met (objective " << *value << ")";
  } else {
    *y = yf;
    *value = f;
    os << "; no feasible point within the limits was met";
  }
  rep.residual_inf = problem.evaluate(*y, &r, nullptr, data) ? r.lpNorm<Eigen::Infinity>() : HUGE_VAL;
  return finish(status, os.str());
}

class NloptInverse final : public InverseBackend {
 public:
  explicit NloptInverse(const InverseBackendOptions& options) : options_(options) {}
  std::string name() const override { return "nlopt"; }
  bool supports(const InverseObjective&) const override { return true; }
  SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y) override {
    double value = 0.0;
    return solve_slsqp(problem, objective, options_, y, &value);
  }

 private:
  InverseBackendOptions options_;
};

// --- nlopt-global ---------------------------------------------------------

// The k-th point (k >= 1) of the Halton sequence in [0, 1)^7: deterministic
// and evenly spread, also for few samples.
Eigen::Matrix<double, 7, 1> halton_point(unsigned k) {
  static constexpr unsigned kBases[7] = {2, 3, 5, 7, 11, 13, 17};
  Eigen::Matrix<double, 7, 1> h;
  for (int d = 0; d < 7; ++d) {
    double f = 1.0, v = 0.0;
    for (unsigned i = k; i > 0; i /= kBases[d]) {
      f /= kBases[d];
      v += f * (i % kBases[d]);
    }
    h(d) = v;
  }
  return h;
}

// Whether the equilibrium at y is stable (MODEL.md §5), by the shared
// equilibrium analysis of the energy form.
bool stable_at(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  const ForwardEquilibrium forward = problem.forward_at(problem.inputs_of(y));
  const Eigen::VectorXd x = problem.forward_state_of(y);
  const EnergyEquilibrium energy(problem.model(), problem.inputs_of(y), problem.load());
  return analyze_equilibrium(energy, energy_variables(forward, x), tip_multipliers(forward, x)).stable;
}

class NloptGlobalInverse final : public InverseBackend {
 public:
  NloptGlobalInverse(const InverseBackendOptions& options, const NloptGlobalOptions& global)
      : options_(options), global_(global) {}
  std::string name() const override { return "nlopt-global"; }
  bool supports(const InverseObjective&) const override { return true; }
  SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y) override;

 private:
  InverseBackendOptions options_;
  NloptGlobalOptions global_;
};

SolveReport NloptGlobalInverse::solve(const InverseEquilibrium& problem, const InverseObjective& objective,
                                      Eigen::VectorXd* y) {
  const auto t0 = Clock::now();
  SolveReport rep;
  rep.solver = name();
  const ReportCloser finish(rep, t0);
  std::ostringstream why;
  if (global_.samples < 0) why << "samples must be >= 0 (got " << global_.samples << ")";
  else if (global_.walk_iterations < 1) why << "walk_iterations must be >= 1 (got " << global_.walk_iterations << ")";
  else if (!(global_.cluster_radius >= 0))
    why << "cluster_radius must be >= 0 (got " << global_.cluster_radius << ")";
  else if (global_.max_local_runs < 0) why << "max_local_runs must be >= 0 (got " << global_.max_local_runs << ")";
  if (!why.str().empty()) return finish(SolveStatus::kInvalidOptions, why.str());

  // The winner: converged and stable before converged (unstable) before
  // merely feasible; then the lowest objective.
  struct Candidate {
    int rank = -1;  // 2 converged and stable, 1 converged, 0 feasible
    double value = HUGE_VAL;
    Eigen::VectorXd y;
    SolveReport report;
    int start = -1;  // 0 the incoming point, k the k-th sample
  } best;
  int evaluations = 0, runs = 0, converged = 0;
  auto polish = [&](Eigen::VectorXd start, int index) {
    double value = HUGE_VAL;
    SolveReport local = solve_slsqp(problem, objective, options_, &start, &value);
    ++runs;
    evaluations += local.iterations;
    if (local.converged()) ++converged;
    if (!(local.residual_inf <= options_.constraint_tolerance) || !std::isfinite(value)) return;
    int rank = local.converged() ? 1 : 0;
    // The stability analysis only where it could change the winner.
    if (rank == 1 && (best.rank < 2 || value < best.value) && stable_at(problem, start)) rank = 2;
    if (rank > best.rank || (rank == best.rank && value < best.value)) {
      best.rank = rank;
      best.value = value;
      best.y = std::move(start);
      best.report = std::move(local);
      best.start = index;
    }
  };

  // Start 0: the incoming point, as `nlopt` takes it.
  const Eigen::VectorXd y_in = *y;
  polish(y_in, 0);
  if (options_.stop_when_feasible && best.rank >= 0) {
    *y = best.y;
    rep.iterations = evaluations;
    rep.residual_inf = best.report.residual_inf;
    return finish(SolveStatus::kConverged, "feasible");
  }

  // Seeds: feasible, stable points within the limits, reached by walking
  // along the solution set from the incoming point towards sampled inputs.
  // A sample is a Halton point of the limits' box drawn towards the
  // incoming inputs by a sampled fraction t in (0, 1]: the box alone would
  // put nearly every seed on the edge of the reachable set (most of the box
  // is out of reach at a given pose). A walk stopped by its iteration cap
  // still ends on the solution set, which is all a seed needs.
  Eigen::VectorXd lower, upper;
  problem.bounds(&lower, &upper);
  const Inputs u_lo = lower.head<6>(), u_hi = upper.head<6>(), u_in = y_in.head<6>();
  InverseBackendOptions walk_options = options_;
  walk_options.stop_when_feasible = false;
  walk_options.max_iterations = global_.walk_iterations;
  auto walker = make_inverse_newton_backend(walk_options);
  const double length = characteristic_length(problem.model());
  struct Seed {
    double value;
    Eigen::VectorXd y;
    int index;
  };
  std::vector<Seed> seeds;
  for (int k = 1; k <= global_.samples; ++k) {
    const Eigen::Matrix<double, 7, 1> h = halton_point(global_.seed + static_cast<unsigned>(k));
    const Inputs corner = u_lo + (u_hi - u_lo).cwiseProduct(h.head<6>());
    const NearestObjective towards(u_in + (1.0 - h(6)) * (corner - u_in), length);
    Eigen::VectorXd start = y_in;
    const SolveReport walk = walker->solve(problem, towards, &start);
    double value = HUGE_VAL;
    if (!(walk.residual_inf <= options_.constraint_tolerance) || !start.allFinite() ||
        (start.head<6>().array() < u_lo.array()).any() || (start.head<6>().array() > u_hi.array()).any() ||
        !objective.evaluate(problem, start, &value, nullptr) || !std::isfinite(value) || !stable_at(problem, start))
      continue;
    seeds.push_back({value, std::move(start), k});
  }

  // Local searches as in MLSL: seeds by increasing objective, each polished
  // unless a better seed lies within cluster_radius (in the metric of
  // `nearest`) — it would most likely fall into the same basin.
  std::sort(seeds.begin(), seeds.end(), [](const Seed& a, const Seed& b) { return a.value < b.value; });
  const Inputs sqrtW = NearestObjective(u_in, length).weights().cwiseSqrt();
  const auto distance = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return (a.head<6>() - b.head<6>()).cwiseProduct(sqrtW).norm();
  };
  int local_runs = 0;
  for (size_t i = 0; i < seeds.size() && local_runs < global_.max_local_runs; ++i) {
    bool clustered = false;
    for (size_t j = 0; j < i && !clustered; ++j) clustered = distance(seeds[j].y, seeds[i].y) < global_.cluster_radius;
    if (clustered) continue;
    ++local_runs;
    polish(seeds[i].y, seeds[i].index);
  }

  rep.iterations = evaluations;
  std::ostringstream os;
  os << runs << " SLSQP run" << (runs == 1 ? "" : "s") << " (the incoming point and " << local_runs << " of "
     << seeds.size() << " feasible, stable seeds from " << global_.samples << " samples), " << converged
     << " converged, " << evaluations << " objective evaluations; ";
  if (best.rank < 0) {
    os << "no feasible point within the limits was found";
    return finish(SolveStatus::kNoProgress, os.str());
  }
  *y = best.y;
  rep.residual_inf = best.report.residual_inf;
  rep.history = std::move(best.report.history);
  os << "best from " << (best.start == 0 ? "the incoming point" : "sample " + std::to_string(best.start))
     << ": objective " << best.value;
  if (best.rank == 2) {
    os << " (" << best.report.message << ")";
    return finish(SolveStatus::kConverged, os.str());
  }
  if (best.rank == 1) {
    os << ", but every optimum found is an unstable equilibrium";
    return finish(SolveStatus::kUnstable, os.str());
  }
  os << ", no run converged (" << best.report.message << ")";
  return finish(best.report.status, os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_nlopt_inverse_backend(const InverseBackendOptions& options) {
  return std::make_unique<NloptInverse>(options);
}

std::unique_ptr<InverseBackend> make_nlopt_global_inverse_backend(const InverseBackendOptions& options,
                                                                   const NloptGlobalOptions& global) {
  return std::make_unique<NloptGlobalInverse>(options, global);
}

}  // namespace ppcm
