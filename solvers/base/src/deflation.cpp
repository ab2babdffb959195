#include "ppcm/solvers/deflation.hpp"

#include <cmath>

namespace ppcm {

double Deflation::factor(const Eigen::VectorXd& x, Eigen::VectorXd* grad_log) const {
  double M = 1.0;
  if (grad_log) grad_log->setZero(x.size());
  for (const Eigen::VectorXd& root : roots) {
    const Eigen::VectorXd d = x - root;
    const double dist2 = d.cwiseProduct(weights).dot(d);
    const double inv = std::pow(dist2, -0.5 * power);  // 1 / |d|_W^p
    const double m = inv + shift;
    M *= m;
    // d/dx log(inv + shift) = -(p/2) inv / (dist2 m) * 2 W d
    if (grad_log) *grad_log -= (power * inv / (dist2 * m)) * weights.cwiseProduct(d);
  }
  return M;
}

bool DeflatedSystem::residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) {
  if (!inner_.residual(x, r)) return false;
  const double M = deflation_.factor(x, nullptr);
  if (!std::isfinite(M)) return false;  // at a deflated root
  *r *= M;
  return true;
}

bool DeflatedSystem::step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) {
  const double M = deflation_.factor(x, &grad_log_);
  if (!std::isfinite(M) || M <= 0) return false;
  r_ = r / M;  // the undeflated residual
  if (!inner_.step(x, r_, dx, info)) return false;
  const double denominator = 1.0 - grad_log_.dot(*dx);
  // Where the deflated step would be infinite or reversed (the Newton step
  // leads straight into a deflated root), keep the undeflated direction.
  if (denominator > 1e-8) *dx /= denominator;
  info->predicted_merit *= M * M;
  return true;
}

}  // namespace ppcm
