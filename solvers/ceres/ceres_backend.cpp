#include "ppcm/solvers/ceres/ceres_backends.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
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

// Block structure (CeresForwardConfig::block_structure): one evaluation of
// ForwardEquilibrium per point, shared by the four residual blocks.
// Ceres announces each point through PrepareForEvaluation with the
// parameter blocks (pointers into x_, the backend's state) already holding
// it; the residual and, when asked for, the dense Jacobian are evaluated
// there once, and each cost function copies its rows and columns. Ceres
// calls everything from one thread per point (the cost functions only read
// the cache unless a point was not announced, see ensure).
class SharedForwardEvaluation final : public ceres::EvaluationCallback {
 public:
  explicit SharedForwardEvaluation(const Eigen::VectorXd& x) : x_(x) {}

  // For a solve of `problem` from the state in x.
  void reset(const ForwardEquilibrium& problem) {
    problem_ = &problem;
    data_ = problem.make_data();
    const int size = problem.layout().size();
    point_.resize(size);
    r_.resize(size);
    J_.resize(size, size);
    has_r_ = has_J_ = false;
  }

  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override {
    if (new_evaluation_point || !has_r_ || point_ != x_) {
      point_ = x_;
      has_r_ = has_J_ = false;
    }
    if (!has_r_ || (evaluate_jacobians && !has_J_)) evaluate(evaluate_jacobians);
  }

  // The cache at the point these parameter blocks hold (blocks: their
  // indices in BlockSlices). Ceres announces every point first, so this only
  // checks; should a point come unannounced, it is evaluated here with the
  // given blocks put into the cached point (a block's rows depend on its
  // own parameters alone, so the others do not matter).
  bool ensure(const BlockSlices& b, const int* blocks, int count, double const* const* parameters, bool jacobian) {
    bool same = has_r_;
    for (int i = 0; i < count && same; ++i)
      same = std::equal(parameters[i], parameters[i] + b.size[blocks[i]], point_.data() + b.offset[blocks[i]]);
    if (same && (!jacobian || has_J_)) return ok_;
    for (int i = 0; i < count; ++i)
      std::copy(parameters[i], parameters[i] + b.size[blocks[i]], point_.data() + b.offset[blocks[i]]);
    evaluate_at_point(jacobian);
    return ok_;
  }

  // |r|_inf at x, from the cache when it holds x.
  double residual_inf_at_state() {
    if (!has_r_ || point_ != x_) {
      point_ = x_;
      has_r_ = has_J_ = false;
      evaluate(false);
    }
    return ok_ ? r_.lpNorm<Eigen::Infinity>() : std::numeric_limits<double>::infinity();
  }

  const Eigen::VectorXd& r() const { return r_; }
  const Eigen::MatrixXd& J() const { return J_; }

 private:
  void evaluate(bool jacobian) {
    point_ = x_;
    evaluate_at_point(jacobian);
  }
  void evaluate_at_point(bool jacobian) {
    ok_ = problem_->evaluate(point_, &r_, jacobian ? &J_ : nullptr, data_) && r_.allFinite() &&
          (!jacobian || J_.allFinite());
    has_r_ = true;
    has_J_ = jacobian;
  }

  const Eigen::VectorXd& x_;  // the state Ceres' parameter blocks live in
  const ForwardEquilibrium* problem_ = nullptr;
  ForwardData data_;
  Eigen::VectorXd point_, r_;
  Eigen::MatrixXd J_;
  bool has_r_ = false, has_J_ = false, ok_ = false;
};

// One residual block of the block structure: some row ranges of the forward
// residual on some of the seven parameter blocks, copied from the shared
// evaluation. Rows of the Jacobian outside these blocks are zero by the
// equations' structure (ForwardLayout: closure_j and joints_j depend on
// theta_j, F_j and pose only; platform on F_1..3 and pose).
class SharedBlockCost final : public ceres::CostFunction {
 public:
  struct Rows {
    int first, count;
  };
  SharedBlockCost(SharedForwardEvaluation& shared, const BlockSlices& slices, std::vector<Rows> rows,
                  std::vector<int> blocks)
      : shared_(shared), slices_(slices), rows_(std::move(rows)), blocks_(std::move(blocks)) {
    int m = 0;
    for (const Rows& r : rows_) m += r.count;
    set_num_residuals(m);
    for (int b : blocks_) mutable_parameter_block_sizes()->push_back(slices_.size[b]);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (!shared_.ensure(slices_, blocks_.data(), static_cast<int>(blocks_.size()), parameters, jacobians != nullptr))
      return false;
    int at = 0;
    for (const Rows& r : rows_) {
      Eigen::Map<Eigen::VectorXd>(residuals + at, r.count) = shared_.r().segment(r.first, r.count);
      at += r.count;
    }
    if (!jacobians) return true;
    const int m = num_residuals();
    for (std::size_t k = 0; k < blocks_.size(); ++k) {
      if (!jacobians[k]) continue;
      const int offset = slices_.offset[blocks_[k]], size = slices_.size[blocks_[k]];
      Eigen::Map<ceres_detail::RowMajorMatrix> out(jacobians[k], m, size);
      at = 0;
      for (const Rows& r : rows_) {
        out.middleRows(at, r.count) = shared_.J().block(r.first, offset, r.count, size);
        at += r.count;
      }
    }
    return true;
  }

 private:
  SharedForwardEvaluation& shared_;
  BlockSlices slices_;
  std::vector<Rows> rows_;
  std::vector<int> blocks_;
};

ceres::LinearSolverType linear_solver_type(CeresLinearSolver s) {
  switch (s) {
    case CeresLinearSolver::kDenseQr: return ceres::DENSE_QR;
    case CeresLinearSolver::kDenseNormalCholesky: return ceres::DENSE_NORMAL_CHOLESKY;
    case CeresLinearSolver::kDenseSchur: return ceres::DENSE_SCHUR;
    case CeresLinearSolver::kSparseSchur: return ceres::SPARSE_SCHUR;
    case CeresLinearSolver::kSparseNormalCholesky: return ceres::SPARSE_NORMAL_CHOLESKY;
  }
  return ceres::DENSE_QR;
}

bool is_schur(CeresLinearSolver s) {
  return s == CeresLinearSolver::kDenseSchur || s == CeresLinearSolver::kSparseSchur;
}

// The Problem of the block structure, built once per size and kept: its
// parameter blocks live in x, the cost functions read the shared evaluation.
struct BlockProblem {
  explicit BlockProblem(const ForwardLayout& L) : layout(L), x(L.size()), shared(x), slices(forward_blocks(L)) {
    ceres::Problem::Options po;
    po.evaluation_callback = &shared;
    problem = std::make_unique<ceres::Problem>(po);
    const std::vector<double*> p = ceres_detail::block_pointers(slices, &x);
    for (int j = 0; j < kNumLimbs; ++j) {
      auto* limb = new SharedBlockCost(shared, slices, {{L.closure_row(j), 3}, {L.joint_row(j), L.np}},
                                       {j, kNumLimbs + j, 6});
      problem->AddResidualBlock(limb, nullptr, {p[j], p[kNumLimbs + j], p[6]});
    }
    auto* platform = new SharedBlockCost(shared, slices, {{L.platform_row(), 3}}, {3, 4, 5, 6});
    problem->AddResidualBlock(platform, nullptr, {p[3], p[4], p[5], p[6]});
    // Schur: the joints of each limb first (they meet only their own limb's
    // block), then the wrenches and the pose.
    ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (int j = 0; j < kNumLimbs; ++j) ordering->AddElementToGroup(p[j], 0);
    for (int k = kNumLimbs; k < kNumBlocks; ++k) ordering->AddElementToGroup(p[k], 1);
  }

  ForwardLayout layout;
  Eigen::VectorXd x;
  SharedForwardEvaluation shared;
  BlockSlices slices;
  std::unique_ptr<ceres::Problem> problem;
  std::shared_ptr<ceres::ParameterBlockOrdering> ordering;
};

class CeresForwardBackend final : public ForwardBackend {
 public:
  CeresForwardBackend(const ForwardBackendOptions& options, const CeresForwardConfig& config)
      : options_(options), config_(config), numeric_(config.numeric_derivatives) {}

  std::string name() const override {
    if (!config_.name.empty()) return config_.name;
    return numeric_ ? "ceres-numeric" : "ceres";
  }

  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    // Said in ppcm's words: Ceres would reject a bad start with a dump of the block.
    SolveGuard finish(name());
    if (!finish.open(options_, *x, problem.layout().size())) return finish.report();
    SolveReport& rep = finish.report();
    const double tolerance = options_.residual_tolerance;
    if (config_.block_structure) {
      if (numeric_) return finish(SolveStatus::kInvalidOptions, "ceres: the block structure takes analytic derivatives");
      return solve_blocks(problem, x, finish);
    }
    if (is_schur(config_.linear_solver))
      return finish(SolveStatus::kInvalidOptions, "ceres: a Schur linear solver needs the block structure");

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
    ceres::Solver::Options o = solver_options(&criterion);
    std::string invalid;
    if (!o.IsValid(&invalid)) return finish(SolveStatus::kInvalidOptions, "ceres refused its options: " + invalid);

    ceres::Solver::Summary summary;
    ceres::Solve(o, &least_squares, &summary);
    rep.iterations = ceres_detail::iterations_of(summary);

    // The verdict is the forward residual at the result, not Ceres' word alone.
    rep.residual_inf = problem.evaluate(*x, &r, nullptr, data) ? r.lpNorm<Eigen::Infinity>()
                                                               : std::numeric_limits<double>::infinity();
    return verdict(summary, finish);
  }

 private:
  // Levenberg-Marquardt with this configuration's linear solver, stopped by
  // the common residual criterion.
  ceres::Solver::Options solver_options(ceres::IterationCallback* criterion) const {
    ceres::Solver::Options o = ceres_detail::levenberg_marquardt_options(options_.max_iterations, options_.deadline);
    o.callbacks.push_back(criterion);
    o.linear_solver_type = linear_solver_type(config_.linear_solver);
    o.num_threads = config_.num_threads;
    return o;
  }

  // The block structure: the kept Problem (rebuilt when the size changes)
  // solved from *x.
  SolveReport solve_blocks(const ForwardEquilibrium& problem, Eigen::VectorXd* x, SolveGuard& finish) {
    SolveReport& rep = finish.report();
    const double tolerance = options_.residual_tolerance;
    const ForwardLayout& L = problem.layout();
    if (!blocks_ || blocks_->layout.np != L.np) blocks_ = std::make_unique<BlockProblem>(L);
    BlockProblem& bp = *blocks_;
    bp.x = *x;
    bp.shared.reset(problem);

    rep.history.reserve(options_.max_iterations);
    ceres_detail::ResidualHistory criterion(
        bp.x, [&] { return bp.shared.residual_inf_at_state(); },
        [tolerance](const ceres::IterationSummary&, double residual_inf) { return residual_inf <= tolerance; },
        &rep.history);
    ceres::Solver::Options o = solver_options(&criterion);
    if (is_schur(config_.linear_solver)) o.linear_solver_ordering = bp.ordering;
    std::string invalid;
    if (!o.IsValid(&invalid)) return finish(SolveStatus::kInvalidOptions, "ceres refused its options: " + invalid);

    ceres::Solver::Summary summary;
    ceres::Solve(o, bp.problem.get(), &summary);
    rep.iterations = ceres_detail::iterations_of(summary);
    *x = bp.x;
    rep.residual_inf = bp.shared.residual_inf_at_state();
    return verdict(summary, finish);
  }

  // Ceres' end in ppcm's terms, rep.residual_inf set.
  SolveReport verdict(const ceres::Solver::Summary& summary, SolveGuard& finish) const {
    SolveReport& rep = finish.report();
    const double tolerance = options_.residual_tolerance;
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

  ForwardBackendOptions options_;
  CeresForwardConfig config_;
  bool numeric_;
  std::unique_ptr<BlockProblem> blocks_;
};

}  // namespace

std::unique_ptr<ForwardBackend> make_ceres_backend(const ForwardBackendOptions& options, bool numeric_derivatives) {
  CeresForwardConfig config;
  config.numeric_derivatives = numeric_derivatives;
  return std::make_unique<CeresForwardBackend>(options, config);
}

CeresForwardConfig ceres_expert_forward_config() {
  CeresForwardConfig c;
  c.block_structure = true;
  c.linear_solver = CeresLinearSolver::kSparseNormalCholesky;
  c.name = "ceres-sparse";
  return c;
}

std::unique_ptr<ForwardBackend> make_ceres_backend(const ForwardBackendOptions& options,
                                                   const CeresForwardConfig& config) {
  return std::make_unique<CeresForwardBackend>(options, config);
}

}  // namespace ppcm
