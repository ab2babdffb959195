#include "ppcm/solvers/dense_newton_system.hpp"

namespace ppcm {

bool DenseNewtonSystem::step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx,
                             NewtonStep* info) {
  if (!residual_.evaluate(x, &scratch_, &J_) || !J_.allFinite()) return false;
  if (J_.rows() == J_.cols()) {
    lu_.compute(J_);
    if (lu_.rcond() > singular_rcond_) {
      *dx = lu_.solve(-r);
      info->minimum_norm = false;
      info->predicted_merit = 0.0;
      return true;
    }
  }
  cod_.setThreshold(singular_rcond_);
  cod_.compute(J_);
  *dx = cod_.solve(-r);
  info->minimum_norm = cod_.rank() < std::min(J_.rows(), J_.cols());
  info->predicted_merit = 0.5 * (r + J_ * *dx).squaredNorm();
  return true;
}

}  // namespace ppcm
