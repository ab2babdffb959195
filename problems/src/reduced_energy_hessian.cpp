#include "ppcm/problems/reduced_energy_hessian.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace ppcm {

namespace {
// How independent the locked rows of nearly straight strips must be (below).
constexpr double kIndependentRows = 1e-3;
// M_j and W^T P W are taken as singular (the shift moved) only where an
// eigenvalue is below 1e-14 of the largest. Both are graded, not nearly
// singular, next to a nearly straight strip: its tip barely moves along it
// (sigma_3 / sigma_1 of A_j down to 1e-6, where structured_rank still says
// 3), so M_j has an eigenvalue of about that ratio squared, and M_j^-1
// puts the strip's axial stiffness into P, beside the platform's soft
// directions (measured: ratios of 1e-11 a few mrad from a straight column).
// The soft eigenvalues of P then carry an error of about eps ||P||, i.e.
// eps (sigma_1 / sigma_3)^2 ||H||: up to 1e-3 ||H|| for a ratio of 1e-6
// (a review's high-precision check), so that the count at a shift that
// close to an eigenvalue may be off by one. The descent does not report
// stability (the analysis does, after Newton), and it keeps a step only
// where the energy decreases: a wrong count costs it steps, not a wrong
// answer.
constexpr double kGradedTolerance = 1e-14;
using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;
}  // namespace

bool ReducedEnergyHessian::prepare(const EnergyEquilibrium& problem, const Eigen::VectorXd& z,
                                   const Multipliers& lambda, const EnergyData& d, bool nearly_parallel) {
  problem_ = &problem;
  const int np = problem.layout().np;
  if (np <= 3) return false;
  LockedRows locked(0, 3);
  bound_ = 0;
  bool nearly_straight = false;
  for (int j = 0; j < kNumLimbs; ++j) {
    LimbPencil& p = limbs_[j];
    if (!p.prepare(problem, j, d, lambda.segment<3>(3 * j), kStructuredRankRatio)) return false;
    if (p.rank == 2) {
      locked.conservativeResize(locked.rows() + 1, 3);
      locked.bottomRows<1>() = p.locked_row();
      Eigen::Matrix3d U;
      nearly_straight = nearly_straight || structured_rank(d.A_theta[j], &U) != 2;  // not exactly straight
    }
    bound_ += p.scale;
    y_[j].resize(np);
  }
  // Nearly straight strips taken as straight whose locked rows (nearly)
  // depend on each other (nearly parallel strips, as near home) would drop
  // a rank of the closure that the real problem has, or keep one it has
  // only by their bend: the null space would gain or turn a dimension, and
  // the count an eigenvalue. Taking a strip as straight turns its row by up
  // to 1e-6, so the rows must be independent by far more than that (1e-3
  // of the largest singular value). Exactly straight strips lose that rank
  // in the real problem too.
  if (nearly_straight && !nearly_parallel &&
      admissible_platform_directions(locked, kIndependentRows, &W_) < locked.rows())
    return false;
  admissible_platform_directions(locked, kAnalysisRankTolerance, &W_);
  dw_ = static_cast<int>(W_.cols());
  H_pose_ = problem.hessian_pose_block(z, lambda);
  bound_ += H_pose_.norm();
  return true;
}

bool ReducedEnergyHessian::factor(double s) {
  count_ = 0;
  Eigen::Matrix3d P = H_pose_ - s * Eigen::Matrix3d::Identity();
  for (LimbPencil& p : limbs_) {
    if (!p.evaluate(s)) return false;
    const auto M_ev = p.M_eigenvalues.head(p.rank).cwiseAbs();
    if (!(M_ev.minCoeff() > kGradedTolerance * M_ev.maxCoeff())) return false;
    count_ += p.count;
    Eigen::Matrix3d M_inv_A_pose;
    for (int c = 0; c < 3; ++c) M_inv_A_pose.col(c) = p.solve_M(p.A_pose.col(c));
    P += p.A_pose.transpose() * M_inv_A_pose;
  }
  if (dw_ > 0) {
    const SmallMatrix PW = W_.transpose() * (0.5 * (P + P.transpose())) * W_;
    const Eigen::SelfAdjointEigenSolver<SmallMatrix> eig(PW, Eigen::EigenvaluesOnly);
    const auto ev = eig.eigenvalues();
    if (!ev.allFinite() || !(ev.cwiseAbs().minCoeff() > kGradedTolerance * ev.cwiseAbs().maxCoeff()))
      return false;
    count_ += static_cast<int>((ev.array() < 0).count());
    P_.topLeftCorner(dw_, dw_) = PW;
  }
  shift_ = s;
  return true;
}

void ReducedEnergyHessian::solve(const Eigen::VectorXd& r, Eigen::VectorXd* p) {
  const EnergyLayout& L = problem_->layout();
  const int np = L.np;
  p->resize(L.size());
  // Each limb's joints for the right-hand side alone, then the pose, then
  // the multipliers and the joints' correction (the elimination of
  // K(s) [p; nu] = [r; 0] in the order of the inertia count).
  Eigen::Vector3d rhs = r.segment<3>(L.pose());
  std::array<Eigen::Vector3d, kNumLimbs> a;
  for (int j = 0; j < kNumLimbs; ++j) {
    LimbPencil& lp = limbs_[j];
    y_[j] = r.segment(L.theta(j), np);
    lp.ldlt.solve_in_place(y_[j]);
    a[j] = *lp.A * y_[j];
    rhs.noalias() -= lp.A_pose.transpose() * lp.solve_M(a[j]);
  }
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
  if (dw_ > 0) {
    const SmallMatrix PW = P_.topLeftCorner(dw_, dw_);
    pose = W_ * PW.partialPivLu().solve(W_.transpose() * rhs);
  }
  p->segment<3>(L.pose()) = pose;
  for (int j = 0; j < kNumLimbs; ++j) {
    const LimbPencil& lp = limbs_[j];
    const Eigen::Vector3d nu = lp.solve_M(a[j] + lp.A_pose * pose);
    p->segment(L.theta(j), np) = y_[j];
    p->segment(L.theta(j), np).noalias() -= lp.X * nu;
  }
}

void ReducedEnergyHessian::multiply(const Eigen::VectorXd& v, Eigen::VectorXd* Hv) const {
  const EnergyLayout& L = problem_->layout();
  Hv->resize(L.size());
  for (int j = 0; j < kNumLimbs; ++j)
    limbs_[j].H.multiply(v.segment(L.theta(j), L.np), Hv->segment(L.theta(j), L.np));
  Hv->segment<3>(L.pose()) = H_pose_ * v.segment<3>(L.pose());
}

bool ReducedEnergyHessian::bracket_smallest(double above, double relative, double floor, double* lo, double* hi) {
  // A shift whose factor is round-off is moved a little: the bracket only
  // needs some shift near the midpoint.
  double a = -1.01 * bound_, b = above;
  if (!factor_near(a, -1e-3 * bound_) || count_ != 0) return false;
  a = shift_;
  if (!factor_near(b, 1e-3 * (b - a)) || count_ < 1) return false;
  b = shift_;
  int c_b = count_;
  for (int it = 0; it < 200; ++it) {
    const double width = b - a, tol = relative * std::min(std::abs(a), std::abs(b)) + floor;
    if (width <= tol && c_b == 1) break;
    if (width <= 1e-3 * tol) break;  // a cluster: as narrow as it needs to be
    if (!factor_near(0.5 * (a + b), 1e-3 * width)) return false;
    if (count_ == 0) {
      a = shift_;
    } else {
      b = shift_;
      c_b = count_;
    }
  }
  *lo = a;
  *hi = b;
  return true;
}

bool ReducedEnergyHessian::lowest_mode(double lo, double floor, Eigen::VectorXd* v, double* rayleigh, bool* settled) {
  if (settled) *settled = false;
  if (!factor_near(lo, -floor)) return false;
  const int N = problem_->layout().size();
  u_.resize(N);
  for (int i = 0; i < N; ++i) u_(i) = 1.0 + 0.5 * std::sin(1.7 * i + 0.3);  // not orthogonal to the mode
  double previous = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 50; ++it) {
    solve(u_, v);  // in null(A)
    const double norm = v->norm();
    if (!(norm > 0) || !std::isfinite(norm)) return false;
    *v /= norm;
    multiply(*v, &w_);
    *rayleigh = v->dot(w_);
    if (std::abs(*rayleigh - previous) <= 1e-8 * std::abs(*rayleigh) + floor) {
      if (settled) *settled = true;
      break;
    }
    previous = *rayleigh;
    u_ = *v;
  }
  return std::isfinite(*rayleigh);
}

bool ReducedEnergyHessian::smallest_eigenpair(Eigen::VectorXd* v, double* eigenvalue) {
  const double floor = 1e-9 * bound_;
  double above = floor;
  while (!(factor_near(above, floor) && count_ >= 1)) {
    above *= 10.0;
    if (!(above <= 10.0 * bound_)) return false;
  }
  double lo = 0.0, hi = 0.0;
  bool settled = false;
  return bracket_smallest(shift_, 1e-3, floor, &lo, &hi) && lowest_mode(lo, floor, v, eigenvalue, &settled) &&
         settled;
}

}  // namespace ppcm
