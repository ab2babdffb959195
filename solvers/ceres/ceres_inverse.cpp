#include "ppcm/solvers/ceres/ceres_backends.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/QR>
#include <ceres/ceres.h>

#include "ceres_common.hpp"

namespace ppcm {

namespace {

using ceres_detail::BlockSlices;
using ceres_detail::DenseCost;
using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;

// The penalty's own stopping test and the release of held inputs: the part
// of grad f that no multipliers balance, relative to |grad f|_inf.
constexpr double kOptimalityTolerance = 1e-6;
// The residual each stage's weight allows, |R|_inf ~ |lambda|_inf / w^2; the
// last stage allows constraint_tolerance / 10.
constexpr double kStageResiduals[] = {1e-3, 1e-5, 1e-7};
constexpr double kFinalStageFraction = 0.1;
// |lambda|_inf for the first weight where the start has no multipliers to
// speak of (grad f = 0); the next stage measures w^2 R.
constexpr double kMultiplierFloor = 1e-6;
// The projection onto R = 0 converges quadratically from the penalty's
// minimum: its own budget, so that a solve cut short still ends feasible.
constexpr int kProjectionIterations = 50;
constexpr int kMaxActiveSetChanges = 12;  // over one solve; each repeats a stage

// u, theta_1..3, F_1..3 in layout order: Ceres' gradients over them are over y.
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

// -1 at the lower limit, +1 at the upper, 0 inside; exact (Ceres projects
// onto its bounds exactly, and held inputs do not move).
using BoundSides = std::array<int, 6>;
BoundSides bound_sides(const Vector& y, const Vector& lower, const Vector& upper) {
  BoundSides side{};
  for (int i = 0; i < 6; ++i) side[i] = y(i) == lower(i) ? -1 : y(i) == upper(i) ? 1 : 0;
  return side;
}

// Per held input, by how much its bound multiplier has the wrong sign (f
// would decrease into the interior): rho = grad f - J^T lambda, lambda by
// least squares over the components not held. Kept beside the verdict
// (InverseProgram::judge) because the release needs to know which input.
Vector wrong_sign(const Matrix& J, const Vector& g, const BoundSides& side) {
  std::vector<int> free;
  for (int i = 0; i < g.size(); ++i)
    if (i >= 6 || side[i] == 0) free.push_back(i);
  const Matrix A = J(Eigen::all, free).transpose();
  const Vector rho = g - J.transpose() * A.colPivHouseholderQr().solve(Vector(g(free)));
  Vector v(6);
  for (int i = 0; i < 6; ++i) v(i) = std::max(0.0, side[i] * rho(i));  // 0 where free
  return v;
}

class CeresInverseBackend final : public InverseBackend {
 public:
  explicit CeresInverseBackend(const InverseBackendOptions& options) : InverseBackend(options) {}
  std::string name() const override { return "ceres"; }
  ObjectiveForms required_forms() const override { return kValueAndGradient | kLeastSquares; }
  SolveReport run(const InverseEquilibrium& problem, const InverseObjective& objective, Vector* y,
                  SolveGuard& guard) override;
};

SolveReport CeresInverseBackend::run(const InverseEquilibrium& problem, const InverseObjective& objective, Vector* y,
                                     SolveGuard& guard) {
  SolveReport& rep = guard.report();
  const InverseLayout& L = problem.layout();
  const double tolerance = options_.constraint_tolerance;
  InverseProgram program(problem, objective, tolerance);
  const Vector &lower = program.lower(), &upper = program.upper();
  *y = y->cwiseMax(lower).cwiseMin(upper);  // Ceres refuses a start outside its bounds

  // One least-squares problem: w R(y) (the weight set per stage) and the
  // objective's residuals r_o(y), each over all blocks.
  const BlockSlices blocks = inverse_blocks(L);
  const std::vector<double*> parameters = ceres_detail::block_pointers(blocks, y);
  ForwardData data = problem.make_data();
  ceres::Problem::Options problem_options;
  problem_options.enable_fast_removal = true;  // the objective block is removed for the projection
  ceres::Problem ls(problem_options);          // owns the cost functions
  auto* equilibrium = new DenseCost(blocks, L.num_constraints(), [&](const Vector& x, Vector* r, Matrix* J) {
    return problem.evaluate(x, r, J, data);
  });
  ls.AddResidualBlock(equilibrium, nullptr, parameters);
  for (int i = 0; i < 6; ++i) {
    ls.SetParameterLowerBound(parameters[kInputBlock], i, lower(i));
    ls.SetParameterUpperBound(parameters[kInputBlock], i, upper(i));
  }

  // Inputs at their limits are held there (a SubsetManifold on u): along an
  // active limit Ceres' projected LM steps crawl (measured: no restoration
  // in 50 iterations 1.6 mm from the solution set).
  BoundSides held = bound_sides(*y, lower, upper);
  auto hold_inputs = [&] {
    std::vector<int> fixed;
    for (int i = 0; i < 6; ++i)
      if (held[i] != 0) fixed.push_back(i);
    ls.SetManifold(parameters[kInputBlock], nullptr);
    if (fixed.size() == 6) return ls.SetParameterBlockConstant(parameters[kInputBlock]);
    ls.SetParameterBlockVariable(parameters[kInputBlock]);
    if (!fixed.empty()) ls.SetManifold(parameters[kInputBlock], new ceres::SubsetManifold(6, fixed));
  };
  auto touched_limit = [&] {  // a free input reached a limit
    const BoundSides now = bound_sides(*y, lower, upper);
    for (int i = 0; i < 6; ++i)
      if (held[i] == 0 && now[i] != 0) return true;
    return false;
  };
  // |R|_inf at *y; a feasible iterate is offered as the best feasible point.
  auto residual_inf = [&] {
    const double r = program.residual_inf(*y);
    if (double f; r <= tolerance) program.cost(*y, &f);
    return r;
  };

  int iterations = 0;
  bool ceres_failed = false;
  std::string ceres_message;
  auto run = [&](int budget, ceres_detail::ResidualHistory::StopTest stop) {
    ceres_detail::ResidualHistory criterion(*y, residual_inf, std::move(stop), &rep.history, iterations);
    ceres::Solver::Options o = ceres_detail::levenberg_marquardt_options(budget, options_.deadline);
    o.callbacks.push_back(&criterion);
    ceres::Solver::Summary summary;
    ceres::Solve(o, &ls, &summary);
    iterations += ceres_detail::iterations_of(summary);
    ceres_message = summary.message;
    ceres_failed = summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE;
  };
  // Equilibrium iterations alone: LM's nearly undamped steps on the
  // underdetermined R are minimum-norm ones, a projection onto R = 0.
  auto project = [&] {
    equilibrium->set_scale(1.0);
    for (int round = 0; round <= kMaxActiveSetChanges; ++round) {
      hold_inputs();
      run(kProjectionIterations, [&](const ceres::IterationSummary&, double r) {
        return r <= kFinalStageFraction * tolerance || touched_limit();
      });
      if (!touched_limit() || ceres_failed) break;
      held = bound_sides(*y, lower, upper);
    }
  };
  // The verdict on *y is InverseProgram::judge's, through finish_inverse_solve.
  auto finish = [&](bool own_test_passed, SolveStatus failure, const std::string& how) {
    rep.iterations = iterations;
    InverseRunEnd end;
    end.has_point = true;
    end.point = *y;
    end.own_test_passed = own_test_passed && !ceres_failed;
    end.failure = ceres_failed ? SolveStatus::kNumericalFailure : failure;
    end.how = how + (ceres_message.empty() ? "" : " (ceres: " + ceres_message + ")");
    return finish_inverse_solve(program, end, guard, y);
  };

  // An infeasible start is projected first: from far off the solution set
  // the weak first stage would let the objective pull the iterates anywhere.
  if (!(residual_inf() <= tolerance)) {
    project();
    if (!(residual_inf() <= tolerance))
      return finish(false, SolveStatus::kNoProgress, "the equilibrium at the pose cannot be restored from the start");
  }
  const int restoration_iterations = iterations;
  Vector g;
  Matrix J;
  if (!program.cost_gradient(*y, &g) || !program.constraint_jacobian(*y, &J)) {
    rep.residual_inf = residual_inf();
    return guard(SolveStatus::kNumericalFailure, "the objective '" + objective.name() + "' cannot be evaluated at the start");
  }
  program.set_start(*y);
  if (program.judge(*y).passed()) {
    std::string how = "the start is optimal";
    if (restoration_iterations > 0) how += " once restored (" + std::to_string(restoration_iterations) + " iterations)";
    ceres_message.clear();
    return finish(true, SolveStatus::kConverged, how);
  }
  // Multipliers at the start: grad f = J^T lambda in the least-squares sense.
  double multiplier = J.transpose().colPivHouseholderQr().solve(g).lpNorm<Eigen::Infinity>();
  auto* objective_cost = new DenseCost(blocks, objective.num_residuals(L), [&](const Vector& x, Vector* r, Matrix* Jo) {
    return objective.residuals(problem, x, r, Jo);
  });
  const ceres::ResidualBlockId objective_block = ls.AddResidualBlock(objective_cost, nullptr, parameters);

  // The penalty stages, each from the minimum of the last.
  std::vector<double> stages;
  for (double r : kStageResiduals)
    if (r > kFinalStageFraction * tolerance) stages.push_back(r);
  stages.push_back(kFinalStageFraction * tolerance);
  double weight2 = 0.0, gradient_scale = g.lpNorm<Eigen::Infinity>();
  auto penalty_budget = [&] { return options_.max_iterations - (iterations - restoration_iterations); };
  int active_set_changes = 0;
  for (std::size_t k = 0; k < stages.size() && penalty_budget() > 0 && !ceres_failed;) {
    weight2 = std::max(multiplier, kMultiplierFloor) / stages[k];
    equilibrium->set_scale(std::sqrt(weight2));
    hold_inputs();
    // Ceres' gradient is grad f + w^2 J^T R: the stationarity residual with
    // the multipliers -w^2 R (projected at the held inputs).
    const bool last = k + 1 == stages.size();
    const double gradient_tolerance = kOptimalityTolerance * gradient_scale;
    run(penalty_budget(), [&, last, gradient_tolerance](const ceres::IterationSummary& s, double r) {
      return touched_limit() || (s.gradient_max_norm <= gradient_tolerance && (!last || r <= tolerance));
    });
    // The active set: hold the inputs that reached a limit; at the stage's
    // minimum, measure its multipliers w^2 |R| and grad f (the start's may
    // vanish, e.g. min-energy at straight strips), and release held inputs
    // whose bound multiplier has the wrong sign. A change repeats the stage.
    bool changed = touched_limit();
    if (!changed) multiplier = weight2 * program.residual_inf(*y);
    if (program.cost_gradient(*y, &g)) gradient_scale = std::max(gradient_scale, g.lpNorm<Eigen::Infinity>());
    if (changed) {
      held = bound_sides(*y, lower, upper);
    } else if (program.constraint_jacobian(*y, &J)) {
      const Vector violation = wrong_sign(J, g, held);
      for (int i = 0; i < 6; ++i)
        if (violation(i) > kOptimalityTolerance * gradient_scale) held[i] = 0, changed = true;
    }
    if (changed && ++active_set_changes <= kMaxActiveSetChanges) continue;
    ++k;
  }
  const int penalty_iterations = iterations - restoration_iterations;
  const bool out_of_budget = penalty_budget() <= 0;

  // Back onto R = 0 with the objective held off, if the penalty left R above the tolerance.
  const bool projected = residual_inf() > tolerance && !ceres_failed;
  if (projected) {
    ls.RemoveResidualBlock(objective_block);
    project();
  }
  std::ostringstream os;
  if (out_of_budget) os << "no convergence within the iteration limit, ";
  os << iterations << " iterations (";
  if (restoration_iterations > 0) os << restoration_iterations << " restoring the equilibrium, ";
  os << penalty_iterations << " penalty, final w^2 = " << weight2;
  if (projected) os << ", then " << iterations - restoration_iterations - penalty_iterations << " projecting onto R = 0";
  os << ")";
  return finish(!out_of_budget && residual_inf() <= tolerance,
                out_of_budget ? SolveStatus::kIterationLimit : SolveStatus::kNoProgress, os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_ceres_inverse_backend(const InverseBackendOptions& options) {
  return std::make_unique<CeresInverseBackend>(options);
}

}  // namespace ppcm
