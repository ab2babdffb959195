#include "ceres_backend.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <ceres/ceres.h>

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;
using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The named variable blocks of the forward layout (theta_1..3, F_1..3, pose)
// as Ceres parameter blocks: offset and size of each in the state vector.
constexpr int kNumBlocks = 7;
struct BlockSlices {
  std::array<int, kNumBlocks> offset{};
  std::array<int, kNumBlocks> size{};
};

BlockSlices forward_blocks(const ForwardLayout& L) {
  BlockSlices b;
  for (int j = 0; j < kNumLimbs; ++j) {
    b.offset[j] = L.theta(j);
    b.size[j] = L.np;
    b.offset[kNumLimbs + j] = L.wrench(j);
    b.size[kNumLimbs + j] = 3;
  }
  b.offset[6] = L.pose();
  b.size[6] = 3;
  return b;
}

// The ForwardEquilibrium seen from Ceres' side: gathers the parameter blocks
// into one state vector and evaluates the residual (and the dense Jacobian)
// into buffers sized once. Ceres calls it from one thread (num_threads = 1),
// hence the mutable workspace behind const Evaluate.
class ForwardBlocksEvaluator {
 public:
  ForwardBlocksEvaluator(const ForwardEquilibrium& problem, const BlockSlices& blocks)
      : problem_(problem),
        blocks_(blocks),
        data_(problem.make_data()),
        x_(problem.layout().size()),
        r_(problem.layout().size()) {}

  int size() const { return problem_.layout().size(); }

  bool evaluate(double const* const* parameters, double* residuals, Eigen::MatrixXd* jacobian) const {
    for (int b = 0; b < kNumBlocks; ++b)
      x_.segment(blocks_.offset[b], blocks_.size[b]) = Eigen::Map<const Eigen::VectorXd>(parameters[b], blocks_.size[b]);
    if (!problem_.evaluate(x_, &r_, jacobian, data_)) return false;
    Eigen::Map<Eigen::VectorXd>(residuals, size()) = r_;
    return true;
  }

  const BlockSlices& blocks() const { return blocks_; }

 private:
  const ForwardEquilibrium& problem_;
  BlockSlices blocks_;
  mutable ForwardData data_;
  mutable Eigen::VectorXd x_, r_;
};

// `ceres`: one cost function over the seven blocks with the closed-form
// Jacobian, its columns sliced into Ceres' per-block (row-major) jacobians.
class AnalyticForwardCost final : public ceres::CostFunction {
 public:
  AnalyticForwardCost(const ForwardEquilibrium& problem, const BlockSlices& blocks)
      : evaluator_(problem, blocks), J_(problem.layout().size(), problem.layout().size()) {
    set_num_residuals(evaluator_.size());
    for (int b = 0; b < kNumBlocks; ++b) mutable_parameter_block_sizes()->push_back(blocks.size[b]);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (!evaluator_.evaluate(parameters, residuals, jacobians ? &J_ : nullptr)) return false;
    if (!jacobians) return true;
    const BlockSlices& s = evaluator_.blocks();
    for (int b = 0; b < kNumBlocks; ++b)
      if (jacobians[b])
        Eigen::Map<RowMajorMatrix>(jacobians[b], J_.rows(), s.size[b]) = J_.middleCols(s.offset[b], s.size[b]);
    return true;
  }

 private:
  ForwardBlocksEvaluator evaluator_;
  mutable Eigen::MatrixXd J_;
};

// `ceres-numeric`: the residual alone, as DynamicNumericDiffCostFunction wants it.
struct ForwardResidualFunctor {
  ForwardBlocksEvaluator evaluator;
  bool operator()(double const* const* parameters, double* residuals) const {
    return evaluator.evaluate(parameters, residuals, nullptr);
  }
};

// Stops the minimiser on the criterion every backend is judged by,
// |r|_inf <= tolerance on the forward residual, which Ceres' own tests
// (relative cost, gradient and step sizes) do not express. Needs
// update_state_every_iteration, so that *x holds the current iterate here.
// It also writes the history: residual_inf is the exact forward |r|_inf at
// the iterate after each iteration, step_inf the inf-norm of the accepted
// change (0 for a rejected trust-region step), step_fraction 1 for an
// accepted step and 0 for a rejected one.
class ForwardResidualCriterion final : public ceres::IterationCallback {
 public:
  ForwardResidualCriterion(const ForwardEquilibrium& problem, const Eigen::VectorXd& x, double tolerance,
                           std::vector<IterationRecord>* history)
      : problem_(problem), x_(x), tolerance_(tolerance), history_(history), data_(problem.make_data()),
        r_(x.size()), x_previous_(x) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    double step_inf = 0.0;
    if (s.iteration == 0 || s.step_is_successful) {
      residual_inf_ = problem_.evaluate(x_, &r_, nullptr, data_) ? r_.lpNorm<Eigen::Infinity>()
                                                                 : std::numeric_limits<double>::infinity();
      step_inf = (x_ - x_previous_).lpNorm<Eigen::Infinity>();
      x_previous_ = x_;
    }
    if (s.iteration > 0)
      history_->push_back({s.iteration, residual_inf_, step_inf, s.step_is_successful ? 1.0 : 0.0, false});
    return residual_inf_ <= tolerance_ ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  const ForwardEquilibrium& problem_;
  const Eigen::VectorXd& x_;
  double tolerance_;
  std::vector<IterationRecord>* history_;
  ForwardData data_;
  Eigen::VectorXd r_, x_previous_;
  double residual_inf_ = std::numeric_limits<double>::infinity();
};

class CeresForwardBackend final : public ForwardBackend {
 public:
  CeresForwardBackend(const ForwardBackendOptions& options, bool numeric_derivatives)
      : options_(options), numeric_(numeric_derivatives) {}

  std::string name() const override { return numeric_ ? "ceres-numeric" : "ceres"; }

  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    const auto t0 = Clock::now();
    SolveReport rep;
    rep.solver = name();
    auto finish = [&](SolveStatus status, std::string message) {
      rep.status = status;
      rep.message = std::move(message);
      rep.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
      return rep;
    };
    const double tolerance = options_.residual_tolerance;
    {
      std::ostringstream why;
      if (options_.max_iterations < 1) why << "max_iterations must be >= 1 (got " << options_.max_iterations << ")";
      else if (!(options_.residual_tolerance > 0))
        why << "residual_tolerance must be > 0 (got " << options_.residual_tolerance << ")";
      else if (x->size() != problem.layout().size())
        why << "the start state has " << x->size() << " entries, the forward layout " << problem.layout().size();
      if (!why.str().empty()) return finish(SolveStatus::kInvalidOptions, why.str());
    }
    // Said here in ppcm's words: Ceres would reject the start with a dump of the block.
    if (!x->allFinite()) return finish(SolveStatus::kNumericalFailure, "the start state is not finite");

    const BlockSlices blocks = forward_blocks(problem.layout());
    ceres::Problem least_squares;  // owns the cost function
    ceres::CostFunction* cost = nullptr;
    if (numeric_) {
      auto* numeric_cost = new ceres::DynamicNumericDiffCostFunction<ForwardResidualFunctor, ceres::CENTRAL>(
          new ForwardResidualFunctor{ForwardBlocksEvaluator(problem, blocks)});
      for (int b = 0; b < kNumBlocks; ++b) numeric_cost->AddParameterBlock(blocks.size[b]);
      numeric_cost->SetNumResiduals(problem.layout().size());
      cost = numeric_cost;
    } else {
      cost = new AnalyticForwardCost(problem, blocks);
    }
    std::vector<double*> parameter_blocks(kNumBlocks);
    for (int b = 0; b < kNumBlocks; ++b) parameter_blocks[b] = x->data() + blocks.offset[b];
    least_squares.AddResidualBlock(cost, nullptr, parameter_blocks);

    rep.history.reserve(options_.max_iterations);
    ForwardResidualCriterion criterion(problem, *x, tolerance, &rep.history);
    ceres::Solver::Options o;
    // Dense QR: the Jacobian is dense (eq. 8) and Debian's Ceres would pick a
    // sparse solver by default.
    o.linear_solver_type = ceres::DENSE_QR;
    o.minimizer_type = ceres::TRUST_REGION;
    o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    o.max_num_iterations = options_.max_iterations;
    // Start nearly undamped (mu = 1/radius on the Jacobi-scaled columns): the
    // default radius 1e4 damps the ill-conditioned directions (axial forces
    // near straight strips, MODEL.md §7; the stiff axial joints) so much that
    // convergence turns linear, e.g. 48 instead of 12 iterations from the arc
    // guess at n = 20, and continuation from the straight configuration stalls.
    // The first step is then Newton's; rejected steps shrink the radius fast.
    o.initial_trust_region_radius = 1e14;
    // Ceres' own tests, set far below what the forward criterion needs, so
    // that Ceres stops by itself only at a stationary point of |r|^2 that is
    // no root (no equilibrium near the start); the criterion callback stops
    // it at an equilibrium.
    o.function_tolerance = 1e-14;
    o.gradient_tolerance = 1e-20;
    o.parameter_tolerance = 1e-15;
    o.update_state_every_iteration = true;
    o.callbacks.push_back(&criterion);
    o.minimizer_progress_to_stdout = false;
    o.logging_type = ceres::SILENT;
    o.num_threads = 1;
    std::string invalid;
    if (!o.IsValid(&invalid)) return finish(SolveStatus::kInvalidOptions, "ceres refused its options: " + invalid);

    ceres::Solver::Summary summary;
    ceres::Solve(o, &least_squares, &summary);
    // Ceres counts rejected trust-region steps as iterations too (Newton's
    // line search does not); iteration 0 is the start.
    rep.iterations = summary.iterations.empty() ? 0 : summary.iterations.back().iteration;

    // The verdict is the forward residual at the result, not Ceres' word alone.
    {
      ForwardData data = problem.make_data();
      Eigen::VectorXd r;
      rep.residual_inf = problem.evaluate(*x, &r, nullptr, data) ? r.lpNorm<Eigen::Infinity>()
                                                                 : std::numeric_limits<double>::infinity();
    }
    std::ostringstream os;
    os << rep.iterations << " iterations, |r|_inf = " << rep.residual_inf;
    if (summary.IsSolutionUsable() && rep.residual_inf <= tolerance)
      return finish(SolveStatus::kConverged, "converged in " + os.str());
    os << " (ceres: " << summary.message << ")";
    switch (summary.termination_type) {
      case ceres::NO_CONVERGENCE:
        return finish(SolveStatus::kIterationLimit, "no convergence within the iteration limit, " + os.str());
      case ceres::CONVERGENCE:
      case ceres::USER_SUCCESS: {
        std::ostringstream no;
        no << "ceres converged to a point whose forward residual is above the tolerance " << tolerance
           << ", a minimum of |r|^2 that is no equilibrium: there may be none near the start; after " << os.str();
        return finish(SolveStatus::kNoProgress, no.str());
      }
      case ceres::FAILURE:
      case ceres::USER_FAILURE:
        break;
    }
    return finish(SolveStatus::kNumericalFailure, "ceres failed after " + os.str());
  }

 private:
  ForwardBackendOptions options_;
  bool numeric_;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_ceres_backend(const ForwardBackendOptions& options, bool numeric_derivatives) {
  return std::make_unique<CeresForwardBackend>(options, numeric_derivatives);
}

}  // namespace ppcm
