#include "ppcm/solvers/ceres/ceres_backends.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <ceres/ceres.h>

#include "ceres_common.hpp"

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;
using ceres_detail::BlockSlices;
using ceres_detail::kNumBlocks;

// The named variable blocks of the forward layout (theta_1..3, F_1..3, pose)
// as Ceres parameter blocks.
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
    ceres_detail::gather_blocks(blocks_, parameters, &x_);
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
    if (jacobians) ceres_detail::scatter_jacobian(evaluator_.blocks(), J_, 1.0, jacobians);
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

class CeresForwardBackend final : public ForwardBackend {
 public:
  CeresForwardBackend(const ForwardBackendOptions& options, bool numeric_derivatives)
      : options_(options), numeric_(numeric_derivatives) {}

  std::string name() const override { return numeric_ ? "ceres-numeric" : "ceres"; }

  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    // Said in ppcm's words: Ceres would reject a bad start with a dump of the block.
    SolveGuard finish(name());
    if (!finish.open(options_, *x, problem.layout().size())) return finish.report();
    SolveReport& rep = finish.report();
    const double tolerance = options_.residual_tolerance;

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
    least_squares.AddResidualBlock(cost, nullptr, ceres_detail::block_pointers(blocks, x));

    // Stops on the criterion every backend is judged by, |r|_inf <= tolerance
    // on the forward residual, checked after every iteration.
    rep.history.reserve(options_.max_iterations);
    ForwardData data = problem.make_data();
    Eigen::VectorXd r(problem.layout().size());
    ceres_detail::ResidualHistory criterion(
        *x,
        [&] {
          return problem.evaluate(*x, &r, nullptr, data) ? r.lpNorm<Eigen::Infinity>()
                                                         : std::numeric_limits<double>::infinity();
        },
        [tolerance](const ceres::IterationSummary&, double residual_inf) { return residual_inf <= tolerance; },
        &rep.history);
    ceres::Solver::Options o = ceres_detail::levenberg_marquardt_options(options_.max_iterations, options_.deadline);
    o.callbacks.push_back(&criterion);
    std::string invalid;
    if (!o.IsValid(&invalid)) return finish(SolveStatus::kInvalidOptions, "ceres refused its options: " + invalid);

    ceres::Solver::Summary summary;
    ceres::Solve(o, &least_squares, &summary);
    rep.iterations = ceres_detail::iterations_of(summary);

    // The verdict is the forward residual at the result, not Ceres' word alone.
    rep.residual_inf = problem.evaluate(*x, &r, nullptr, data) ? r.lpNorm<Eigen::Infinity>()
                                                               : std::numeric_limits<double>::infinity();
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
