// Private to solvers/ceres/ (included by its .cpp files only, so Ceres'
// headers stay inside the backend): what the forward and inverse Ceres
// backends share. The named variable blocks as Ceres parameter blocks, a
// dense Jacobian sliced into Ceres' per-block jacobians, a dense residual
// function as one cost function, the solver set-up and the callback that
// records the history on the exact residual.
#pragma once

#include <array>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "ppcm/solvers/solve_report.hpp"

namespace ppcm::ceres_detail {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Seven named blocks in both forms: forward (theta_1..3, F_1..3, pose),
// inverse (u, theta_1..3, F_1..3). Offset and size of each in the state vector.
constexpr int kNumBlocks = 7;
struct BlockSlices {
  std::array<int, kNumBlocks> offset{};
  std::array<int, kNumBlocks> size{};
};

// The parameter blocks gathered into one state vector (sized by the caller).
inline void gather_blocks(const BlockSlices& b, double const* const* parameters, Eigen::VectorXd* x) {
  for (int k = 0; k < kNumBlocks; ++k)
    x->segment(b.offset[k], b.size[k]) = Eigen::Map<const Eigen::VectorXd>(parameters[k], b.size[k]);
}

// The columns of a dense Jacobian (times scale) into Ceres' row-major
// per-block jacobians; blocks Ceres does not ask for (null) are skipped.
inline void scatter_jacobian(const BlockSlices& b, const Eigen::MatrixXd& J, double scale, double** jacobians) {
  for (int k = 0; k < kNumBlocks; ++k)
    if (jacobians[k])
      Eigen::Map<RowMajorMatrix>(jacobians[k], J.rows(), b.size[k]) = scale * J.middleCols(b.offset[k], b.size[k]);
}

// A dense residual function of the whole state x (gathered from the seven
// blocks), times a scale set between solves, as one Ceres cost function: f
// fills r and, if J is not null, dr/dx (rows x x.size()); false where it
// cannot be evaluated (Ceres then rejects the step). Ceres calls it from one
// thread (num_threads = 1), hence the mutable workspace.
class DenseCost final : public ceres::CostFunction {
 public:
  using Function = std::function<bool(const Eigen::VectorXd& x, Eigen::VectorXd* r, Eigen::MatrixXd* J)>;
  DenseCost(const BlockSlices& blocks, int num_residuals, Function f)
      : blocks_(blocks), f_(std::move(f)) {
    set_num_residuals(num_residuals);
    int size = 0;  // the blocks partition x
    for (int k = 0; k < kNumBlocks; ++k) {
      mutable_parameter_block_sizes()->push_back(blocks.size[k]);
      size += blocks.size[k];
    }
    x_.resize(size);
  }
  void set_scale(double s) { scale_ = s; }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    gather_blocks(blocks_, parameters, &x_);
    if (!f_(x_, &r_, jacobians ? &J_ : nullptr) || r_.size() != num_residuals() || !r_.allFinite()) return false;
    Eigen::Map<Eigen::VectorXd>(residuals, r_.size()) = scale_ * r_;
    if (jacobians) scatter_jacobian(blocks_, J_, scale_, jacobians);
    return true;
  }

 private:
  BlockSlices blocks_;
  Function f_;
  mutable Eigen::VectorXd x_, r_;
  mutable Eigen::MatrixXd J_;
  double scale_ = 1.0;
};

// Pointers into x, one per block: Ceres works on x in place.
inline std::vector<double*> block_pointers(const BlockSlices& b, Eigen::VectorXd* x) {
  std::vector<double*> p(kNumBlocks);
  for (int k = 0; k < kNumBlocks; ++k) p[k] = x->data() + b.offset[k];
  return p;
}

// Levenberg-Marquardt with dense QR, silent, on one thread, the state
// updated every iteration (for the callbacks).
inline ceres::Solver::Options levenberg_marquardt_options(int max_iterations, const Deadline& deadline) {
  ceres::Solver::Options o;
  if (!deadline.none()) o.max_solver_time_in_seconds = deadline.remaining_s();
  // Dense QR: the Jacobian is dense (eq. 8) and Debian's Ceres would pick a
  // sparse solver by default.
  o.linear_solver_type = ceres::DENSE_QR;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.max_num_iterations = max_iterations;
  // Start nearly undamped (mu = 1/radius on the Jacobi-scaled columns): the
  // default radius 1e4 damps the ill-conditioned directions (axial forces
  // near straight strips, docs/model.md §14; the stiff axial joints) so much that
  // convergence turns linear, e.g. 48 instead of 12 iterations from the arc
  // guess at n = 20, and continuation from the straight configuration stalls.
  // The first step is then Newton's; rejected steps shrink the radius fast.
  o.initial_trust_region_radius = 1e14;
  // Ceres' own tests, set far below what the ppcm criteria need, so that
  // Ceres stops by itself only at a stationary point of its cost; the
  // callbacks stop it on ppcm's criteria.
  o.function_tolerance = 1e-14;
  o.gradient_tolerance = 1e-20;
  o.parameter_tolerance = 1e-15;
  o.update_state_every_iteration = true;
  o.minimizer_progress_to_stdout = false;
  o.logging_type = ceres::SILENT;
  o.num_threads = 1;
  return o;
}

// Ceres' iterations in a summary, rejected trust-region steps included
// (Newton's line search does not count those); iteration 0 is the start.
inline int iterations_of(const ceres::Solver::Summary& s) {
  return s.iterations.empty() ? 0 : s.iterations.back().iteration;
}

// Writes the history on an exact residual and stops the minimiser on a
// ppcm criterion, which Ceres' own tests (relative cost, gradient and step
// sizes) do not express. Needs update_state_every_iteration, so that x holds
// the current iterate here. residual_inf is the exact |r|_inf at the iterate
// after each iteration, step_inf the inf-norm of the accepted change (0 for
// a rejected trust-region step), step_fraction 1 for an accepted step and 0
// for a rejected one; iterations are numbered from first_iteration + 1 (for
// several solves in one report).
class ResidualHistory final : public ceres::IterationCallback {
 public:
  using ResidualNorm = std::function<double()>;  // |r|_inf at x, +inf where it cannot be evaluated
  using StopTest = std::function<bool(const ceres::IterationSummary&, double residual_inf)>;

  ResidualHistory(const Eigen::VectorXd& x, ResidualNorm residual_inf, StopTest stop,
                  std::vector<IterationRecord>* history, int first_iteration = 0)
      : x_(x),
        residual_inf_of_(std::move(residual_inf)),
        stop_(std::move(stop)),
        history_(history),
        first_iteration_(first_iteration),
        x_previous_(x) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    double step_inf = 0.0;
    if (s.iteration == 0 || s.step_is_successful) {
      residual_inf_ = residual_inf_of_();
      step_inf = (x_ - x_previous_).lpNorm<Eigen::Infinity>();
      x_previous_ = x_;
    }
    if (s.iteration > 0)
      history_->push_back(
          {first_iteration_ + s.iteration, residual_inf_, step_inf, s.step_is_successful ? 1.0 : 0.0, false});
    return stop_(s, residual_inf_) ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

  double residual_inf() const { return residual_inf_; }

 private:
  const Eigen::VectorXd& x_;
  ResidualNorm residual_inf_of_;
  StopTest stop_;
  std::vector<IterationRecord>* history_;
  int first_iteration_;
  Eigen::VectorXd x_previous_;
  double residual_inf_ = std::numeric_limits<double>::infinity();
};

}  // namespace ppcm::ceres_detail
