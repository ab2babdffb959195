#include "ceres_inverse.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/QR>
#include <ceres/ceres.h>

#include "ceres_common.hpp"

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;
using ceres_detail::BlockSlices;
using ceres_detail::kNumBlocks;

constexpr double kInf = std::numeric_limits<double>::infinity();

// First-order optimality: the part of grad f that no multipliers balance,
// relative to the objective's gradient scale (see stationarity_violation).
constexpr double kOptimalityTolerance = 1e-6;
// The penalty stages: the equilibrium residual each stage's weight allows,
// |R|_inf ~ |lambda|_inf / w^2; the last stage allows constraint_tolerance / 10.
constexpr double kStageResiduals[] = {1e-3, 1e-5, 1e-7};
constexpr double kFinalStageFraction = 0.1;
// Where the start has no multipliers to speak of (grad f = 0 there), the
// first weight is set as if |lambda|_inf were this; the next stage then
// measures lambda = w^2 R at the first stage's minimum.
constexpr double kMultiplierFloor = 1e-6;
// The projection onto R = 0 converges quadratically from the penalty's
// minimum (|R| ~ the tolerance): a handful of iterations, given their own
// budget so that a solve cut short still ends on the solution set.
constexpr int kProjectionIterations = 50;
// Inputs reaching or leaving their limits, over one solve: each change
// repeats a stage; the bound stops cycling.
constexpr int kMaxActiveSetChanges = 12;

// The named blocks of the inverse layout (u, theta_1..3, F_1..3) as Ceres
// parameter blocks; in layout order, so that Ceres' gradients over them are
// gradients over y.
BlockSlices inverse_blocks(const InverseLayout& L) {
  BlockSlices b;
  b.offset[0] = InverseLayout::inputs();
  b.size[0] = 6;
  for (int j = 0; j < kNumLimbs; ++j) {
    b.offset[1 + j] = L.theta(j);
    b.size[1 + j] = L.np;
    b.offset[1 + kNumLimbs + j] = L.wrench(j);
    b.size[1 + kNumLimbs + j] = 3;
  }
  return b;
}
constexpr int kInputBlock = 0;
int theta_block(int j) { return 1 + j; }

// w R(y): the equilibrium at the pose (InverseEquilibrium's constraints and
// their closed-form Jacobian), the weight set between solves. Ceres calls it
// from one thread (num_threads = 1), hence the mutable workspace.
class WeightedEquilibriumCost final : public ceres::CostFunction {
 public:
  WeightedEquilibriumCost(const InverseEquilibrium& problem, const BlockSlices& blocks)
      : problem_(problem),
        blocks_(blocks),
        data_(problem.make_data()),
        y_(problem.layout().size()),
        c_(problem.layout().num_constraints()),
        J_(problem.layout().num_constraints(), problem.layout().size()) {
    set_num_residuals(problem.layout().num_constraints());
    for (int b = 0; b < kNumBlocks; ++b) mutable_parameter_block_sizes()->push_back(blocks.size[b]);
  }

  void set_weight(double w) { weight_ = w; }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    ceres_detail::gather_blocks(blocks_, parameters, &y_);
    if (!problem_.evaluate(y_, &c_, jacobians ? &J_ : nullptr, data_)) return false;
    Eigen::Map<Eigen::VectorXd>(residuals, c_.size()) = weight_ * c_;
    if (jacobians) ceres_detail::scatter_jacobian(blocks_, J_, weight_, jacobians);
    return true;
  }

 private:
  const InverseEquilibrium& problem_;
  BlockSlices blocks_;
  mutable ForwardData data_;
  mutable Eigen::VectorXd y_, c_;
  mutable Eigen::MatrixXd J_;
  double weight_ = 1.0;
};

// `nearest` as residuals: sqrt(W) (u - u_ref), on the input block.
class NearestResiduals final : public ceres::SizedCostFunction<6, 6> {
 public:
  explicit NearestResiduals(const NearestObjective& o) : reference_(o.reference()), sqrt_w_(o.weights().cwiseSqrt()) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Inputs> u(parameters[0]);
    Eigen::Map<Inputs> r(residuals);
    r = sqrt_w_.cwiseProduct(u - reference_);
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> J(jacobians[0]);
      J = sqrt_w_.asDiagonal();
    }
    return true;
  }

 private:
  Inputs reference_, sqrt_w_;
};

// `min-energy` as residuals, one block per limb: sqrt(k_p) theta_j, with
// the passive stiffnesses of the limb's chain.
class LimbEnergyResiduals final : public ceres::CostFunction {
 public:
  explicit LimbEnergyResiduals(const Eigen::VectorXd& stiffness) : sqrt_k_(stiffness.cwiseSqrt()) {
    set_num_residuals(static_cast<int>(sqrt_k_.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(sqrt_k_.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int n = static_cast<int>(sqrt_k_.size());
    Eigen::Map<Eigen::VectorXd>(residuals, n) =
        sqrt_k_.cwiseProduct(Eigen::Map<const Eigen::VectorXd>(parameters[0], n));
    if (jacobians && jacobians[0]) Eigen::Map<ceres_detail::RowMajorMatrix>(jacobians[0], n, n) = sqrt_k_.asDiagonal();
    return true;
  }

 private:
  Eigen::VectorXd sqrt_k_;
};

bool is_min_energy(const InverseObjective& o) { return o.name() == "min-energy"; }

// The objective's residual blocks added to the least-squares problem; their
// 1/2 |r_o|^2 is f (checked at the start against the objective itself).
std::vector<ceres::ResidualBlockId> add_objective(ceres::Problem* ls, const InverseEquilibrium& problem,
                                                  const InverseObjective& objective,
                                                  const std::vector<double*>& parameters) {
  std::vector<ceres::ResidualBlockId> ids;
  if (const auto* nearest = dynamic_cast<const NearestObjective*>(&objective)) {
    ids.push_back(ls->AddResidualBlock(new NearestResiduals(*nearest), nullptr, parameters[kInputBlock]));
  } else if (is_min_energy(objective)) {
    for (int j = 0; j < kNumLimbs; ++j)
      ids.push_back(ls->AddResidualBlock(new LimbEnergyResiduals(problem.forward().chain(j).passive_stiffness), nullptr,
                                         parameters[theta_block(j)]));
  }
  return ids;
}

// Where each input is: -1 at its lower limit, +1 at its upper one, 0
// inside. Exact comparisons: Ceres projects onto its bounds exactly, and
// held inputs do not move.
using BoundSides = std::array<int, 6>;
BoundSides bound_sides(const Eigen::VectorXd& y, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  BoundSides side{};
  for (int i = 0; i < 6; ++i) side[i] = y(i) == lower(i) ? -1 : y(i) == upper(i) ? 1 : 0;
  return side;
}

// First-order optimality of min f s.t. R(y) = 0, lo <= u <= hi: with lambda
// the least-squares multipliers over the components not at a limit,
// rho = grad f - J^T lambda. Per component, the violation: |rho_i| where
// free; at a limit, the amount by which rho_i has the wrong sign (a
// negative bound multiplier: f would decrease into the interior).
Eigen::VectorXd stationarity_violation(const Eigen::MatrixXd& J, const Eigen::VectorXd& g, const BoundSides& side) {
  const int n = static_cast<int>(g.size());
  std::vector<int> free;
  free.reserve(n);
  for (int i = 0; i < n; ++i)
    if (i >= 6 || side[i] == 0) free.push_back(i);
  Eigen::MatrixXd A(free.size(), J.rows());
  Eigen::VectorXd b(free.size());
  for (std::size_t k = 0; k < free.size(); ++k) {
    A.row(k) = J.col(free[k]).transpose();
    b(k) = g(free[k]);
  }
  const Eigen::VectorXd lambda = A.colPivHouseholderQr().solve(b);
  Eigen::VectorXd violation = g - J.transpose() * lambda;
  for (int i = 0; i < n; ++i)
    violation(i) = i < 6 && side[i] != 0 ? std::max(0.0, side[i] * violation(i)) : std::abs(violation(i));
  return violation;
}

class CeresInverseBackend final : public InverseBackend {
 public:
  explicit CeresInverseBackend(const InverseBackendOptions& options) : options_(options) {}

  std::string name() const override { return "ceres"; }

  bool supports(const InverseObjective& objective) const override {
    return dynamic_cast<const NearestObjective*>(&objective) != nullptr || is_min_energy(objective);
  }

  SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y) override;

 private:
  InverseBackendOptions options_;
};

SolveReport CeresInverseBackend::solve(const InverseEquilibrium& problem, const InverseObjective& objective,
                                       Eigen::VectorXd* y) {
  const auto t0 = Clock::now();
  SolveReport rep;
  rep.solver = name();
  const ReportCloser finish(rep, t0);
  const InverseLayout& L = problem.layout();
  const double tolerance = options_.constraint_tolerance;
  {
    std::ostringstream why;
    if (std::string bad; !options_.validate(&bad)) why << bad;
    else if (y->size() != L.size())
      why << "the start has " << y->size() << " entries, the inverse layout " << L.size();
    else if (!supports(objective))
      why << "the ceres inverse backend cannot write the objective '" << objective.name() << "' as least squares";
    if (!why.str().empty()) return finish(SolveStatus::kInvalidOptions, why.str());
  }
  if (!y->allFinite()) return finish(SolveStatus::kNumericalFailure, "the start is not finite");

  // Ceres refuses a start outside its bounds; the penalty needs no feasible
  // start, so the inputs are clamped into the limits.
  Eigen::VectorXd lower, upper;
  problem.bounds(&lower, &upper);
  *y = y->cwiseMax(lower).cwiseMin(upper);

  const BlockSlices blocks = inverse_blocks(L);
  const std::vector<double*> parameters = ceres_detail::block_pointers(blocks, y);
  ceres::Problem::Options problem_options;
  problem_options.enable_fast_removal = true;  // the objective block is removed for the projection
  ceres::Problem ls(problem_options);          // owns the cost functions
  auto* equilibrium = new WeightedEquilibriumCost(problem, blocks);
  ls.AddResidualBlock(equilibrium, nullptr, parameters);
  for (int i = 0; i < 6; ++i) {
    ls.SetParameterLowerBound(parameters[kInputBlock], i, lower(i));
    ls.SetParameterUpperBound(parameters[kInputBlock], i, upper(i));
  }

  // Inputs held at their limits (the active set), as a SubsetManifold on
  // the input block: Ceres' bounds alone only project each step onto the
  // box, and along an active limit the projected LM steps crawl (measured:
  // no restoration in 50 iterations 1.6 mm from the solution set).
  BoundSides held = bound_sides(*y, lower, upper);
  auto hold_inputs = [&] {
    std::vector<int> fixed;
    for (int i = 0; i < 6; ++i)
      if (held[i] != 0) fixed.push_back(i);
    if (fixed.size() == 6) {
      ls.SetManifold(parameters[kInputBlock], nullptr);
      ls.SetParameterBlockConstant(parameters[kInputBlock]);
      return;
    }
    ls.SetParameterBlockVariable(parameters[kInputBlock]);
    ls.SetManifold(parameters[kInputBlock], fixed.empty() ? nullptr : new ceres::SubsetManifold(6, fixed));
  };
  // A free input that reached a limit during a solve: hold it, solve again.
  auto touched_limit = [&] {
    const BoundSides now = bound_sides(*y, lower, upper);
    for (int i = 0; i < 6; ++i)
      if (held[i] == 0 && now[i] != 0) return true;
    return false;
  };

  ForwardData data = problem.make_data();
  Eigen::VectorXd R(L.num_constraints()), g(L.size());
  Eigen::MatrixXd J(L.num_constraints(), L.size());
  auto residual_inf = [&] { return problem.evaluate(*y, &R, nullptr, data) ? R.lpNorm<Eigen::Infinity>() : kInf; };

  rep.history.reserve(options_.max_iterations + 2 * kProjectionIterations);
  int iterations = 0;
  bool ceres_failed = false;
  std::string ceres_message;
  // One Ceres solve on ls as it stands, stopped by `stop` or after `budget` iterations.
  auto run = [&](int budget, ceres_detail::ResidualHistory::StopTest stop) {
    ceres_detail::ResidualHistory criterion(*y, residual_inf, std::move(stop), &rep.history, iterations);
    ceres::Solver::Options o = ceres_detail::levenberg_marquardt_options(budget);
    o.callbacks.push_back(&criterion);
    ceres::Solver::Summary summary;
    ceres::Solve(o, &ls, &summary);
    iterations += ceres_detail::iterations_of(summary);
    ceres_message = summary.message;
    ceres_failed = summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE;
  };
  // Pure equilibrium iterations (the objective held off): LM's nearly
  // undamped steps on the underdetermined R are minimum-norm ones, a
  // projection onto R = 0 that stays within the limits.
  auto project = [&] {
    equilibrium->set_weight(1.0);
    for (int round = 0; round <= kMaxActiveSetChanges; ++round) {
      hold_inputs();
      run(kProjectionIterations, [&](const ceres::IterationSummary&, double r) {
        return r <= kFinalStageFraction * tolerance || touched_limit();
      });
      if (!touched_limit() || ceres_failed) break;
      held = bound_sides(*y, lower, upper);
    }
  };

  // An infeasible start (or one the clamping moved) is projected first: from
  // far off the solution set the weak first stage would let the objective
  // pull the iterates anywhere.
  if (!(residual_inf() <= tolerance)) {
    project();
    rep.iterations = iterations;
    rep.residual_inf = residual_inf();
    if (!(rep.residual_inf <= tolerance)) {
      std::ostringstream os;
      os << "the equilibrium at the pose cannot be restored from the start: |r|_inf = " << rep.residual_inf << " after "
         << iterations << " iterations (ceres: " << ceres_message << ")";
      return finish(SolveStatus::kNoProgress, os.str());
    }
  }
  const int restoration_iterations = iterations;

  // The objective: its residual form must reproduce it (value and
  // gradient); the gradient scale and the multiplier estimate at the start.
  const std::vector<ceres::ResidualBlockId> objective_blocks = add_objective(&ls, problem, objective, parameters);
  double f_start = 0.0;
  if (!objective.evaluate(problem, *y, &f_start, &g) || !g.allFinite())
    return finish(SolveStatus::kNumericalFailure,
                  "the objective '" + objective.name() + "' cannot be evaluated at the start");
  {
    // Over the full input block: a manifold would shorten Ceres' gradient to its tangent.
    ls.SetParameterBlockVariable(parameters[kInputBlock]);
    ls.SetManifold(parameters[kInputBlock], nullptr);
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = parameters;
    eo.residual_blocks = objective_blocks;
    double cost = 0.0;
    std::vector<double> gradient;
    const bool ok = ls.Evaluate(eo, &cost, nullptr, &gradient, nullptr);
    const double gap =
        ok ? (Eigen::Map<const Eigen::VectorXd>(gradient.data(), L.size()) - g).lpNorm<Eigen::Infinity>() : kInf;
    if (!ok || std::abs(cost - f_start) > 1e-10 * std::abs(f_start) + 1e-300 ||
        gap > 1e-8 * g.lpNorm<Eigen::Infinity>() + 1e-300) {
      std::ostringstream os;
      os << "the least-squares form of '" << objective.name() << "' does not reproduce it at the start (value " << cost
         << " against " << f_start << ", gradient off by " << gap << ")";
      return finish(SolveStatus::kNumericalFailure, os.str());
    }
  }
  const Eigen::VectorXd y_start = *y;  // feasible
  const double r_start = residual_inf();
  const double g_start = g.lpNorm<Eigen::Infinity>();
  if (!problem.evaluate(*y, &R, &J, data))
    return finish(SolveStatus::kNumericalFailure, "the equilibrium cannot be evaluated at the start");
  // Multipliers at the start: grad f = J^T lambda in the least-squares sense.
  double multiplier = J.transpose().colPivHouseholderQr().solve(g).lpNorm<Eigen::Infinity>();

  // The verdict at *y: feasibility, first-order optimality (relative to the
  // larger of the objective's gradient at the start and here, so that an
  // optimum where grad f vanishes is judged too). Leaves R, J, g at *y.
  double optimality = kInf, f = 0.0;
  auto judge = [&] {
    rep.residual_inf = residual_inf();
    if (!problem.evaluate(*y, &R, &J, data) || !objective.evaluate(problem, *y, &f, &g)) return false;
    const double scale = std::max(g_start, g.lpNorm<Eigen::Infinity>());
    optimality = stationarity_violation(J, g, bound_sides(*y, lower, upper)).maxCoeff() / (scale > 0 ? scale : 1.0);
    const bool within_limits = (y->head<6>().array() >= lower.head<6>().array()).all() &&
                               (y->head<6>().array() <= upper.head<6>().array()).all();
    return rep.residual_inf <= tolerance && within_limits && optimality <= kOptimalityTolerance;
  };
  if (judge()) {
    rep.iterations = iterations;
    std::ostringstream os;
    os << "the start is optimal";
    if (restoration_iterations > 0) os << " once restored (" << restoration_iterations << " iterations)";
    os << ": |r|_inf = " << rep.residual_inf << ", stationarity " << optimality;
    return finish(SolveStatus::kConverged, os.str());
  }

  // The penalty stages, each from the minimum of the last.
  std::vector<double> stages;
  for (double r : kStageResiduals)
    if (r > kFinalStageFraction * tolerance) stages.push_back(r);
  stages.push_back(kFinalStageFraction * tolerance);
  double weight2 = 0.0;
  double gradient_scale = g_start;
  auto penalty_budget = [&] { return options_.max_iterations - (iterations - restoration_iterations); };
  int active_set_changes = 0;
  for (std::size_t k = 0; k < stages.size() && penalty_budget() > 0 && !ceres_failed;) {
    weight2 = std::max(multiplier, kMultiplierFloor) / stages[k];
    equilibrium->set_weight(std::sqrt(weight2));
    hold_inputs();
    const bool last = k + 1 == stages.size();
    // Ceres' gradient is grad f + w^2 J^T R: the stationarity residual with
    // the multipliers -w^2 R (projected at active bounds).
    const double gradient_tolerance = kOptimalityTolerance * gradient_scale;
    run(penalty_budget(), [&, last, gradient_tolerance](const ceres::IterationSummary& s, double r) {
      return touched_limit() || (s.gradient_max_norm <= gradient_tolerance && (!last || r <= tolerance));
    });
    // The active set: hold the inputs that reached a limit; at the stage's
    // minimum, release held ones whose bound multiplier has the wrong sign.
    // A change repeats the stage (at most kMaxActiveSetChanges in all).
    bool changed = touched_limit();
    // At this stage's minimum (not where a limit cut it short): its
    // multipliers w^2 |R|, and the objective's gradient there (the start's
    // may vanish, e.g. min-energy at straight strips).
    if (!changed) multiplier = weight2 * residual_inf();
    if (objective.evaluate(problem, *y, &f, &g)) gradient_scale = std::max(gradient_scale, g.lpNorm<Eigen::Infinity>());
    if (changed) {
      held = bound_sides(*y, lower, upper);
    } else if (problem.evaluate(*y, &R, &J, data)) {
      const Eigen::VectorXd violation = stationarity_violation(J, g, held);
      for (int i = 0; i < 6; ++i)
        if (held[i] != 0 && violation(i) > kOptimalityTolerance * gradient_scale) {
          held[i] = 0;
          changed = true;
        }
    }
    if (changed && ++active_set_changes <= kMaxActiveSetChanges) continue;
    ++k;
  }
  const int penalty_iterations = iterations - restoration_iterations;
  const std::string penalty_message = ceres_message;  // how the penalty's last solve ended

  // Back onto R = 0 with the objective held off, if the penalty left R above the tolerance.
  bool projected = false;
  if (residual_inf() > tolerance && !ceres_failed) {
    for (ceres::ResidualBlockId id : objective_blocks) ls.RemoveResidualBlock(id);
    project();
    projected = true;
  }
  rep.iterations = iterations;

  const bool optimal = judge();
  std::ostringstream os;
  os << iterations << " iterations (";
  if (restoration_iterations > 0) os << restoration_iterations << " restoring the equilibrium, ";
  os << penalty_iterations << " penalty, final w^2 = " << weight2;
  if (projected)
    os << ", then " << iterations - restoration_iterations - penalty_iterations << " projecting onto R = 0";
  os << "), |r|_inf = " << rep.residual_inf << ", stationarity " << optimality;
  if (optimal) return finish(SolveStatus::kConverged, "converged in " + os.str());

  // Not optimal: leave the best feasible point met.
  const bool feasible = rep.residual_inf <= tolerance;
  if (!feasible || f > f_start) {
    *y = y_start;
    rep.residual_inf = r_start;
    os << "; returning the (restored) start, the best feasible point";
  }
  os << " (ceres: " << (ceres_failed ? ceres_message : penalty_message) << ")";
  if (ceres_failed) return finish(SolveStatus::kNumericalFailure, "ceres failed after " + os.str());
  if (penalty_budget() <= 0)
    return finish(SolveStatus::kIterationLimit, "no convergence within the iteration limit, " + os.str());
  if (!feasible) return finish(SolveStatus::kNoProgress, "the equilibrium could not be restored after " + os.str());
  return finish(SolveStatus::kNoProgress, "stopped at a point that is not first-order optimal after " + os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_ceres_inverse_backend(const InverseBackendOptions& options) {
  return std::make_unique<CeresInverseBackend>(options);
}

}  // namespace ppcm
