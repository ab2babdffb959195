#include "ppcm/problems/equilibrium_analysis.hpp"

#include "ppcm/problems/chain_hessian.hpp"
#include "ppcm/problems/limb_pencil.hpp"
#include "ppcm/problems/state_conversion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

namespace ppcm {

EquilibriumAnalysis analyze_equilibrium_dense(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
                                              const Eigen::Matrix<double, 9, 1>& lambda) {
  using Eigen::MatrixXd;
  EquilibriumAnalysis out;
  EnergyData d = problem.make_data();
  problem.evaluate_constraints(x, nullptr, d);
  const int np = problem.layout().np;

  struct LimbSplit {
    MatrixXd Y, Z, M_pinv, U_perp;
  };
  std::array<LimbSplit, kNumLimbs> split;
  std::vector<Eigen::RowVector3d> locked_rows;  // U_perp^T P_j: platform directions a limb forbids
  for (int j = 0; j < kNumLimbs; ++j) {
    Eigen::ColPivHouseholderQR<MatrixXd> qr(d.A_theta[j].transpose());
    qr.setThreshold(kAnalysisRankTolerance);
    const int r = static_cast<int>(qr.rank());
    const MatrixXd Q = qr.householderQ();
    split[j].Y = Q.leftCols(r);
    split[j].Z = Q.rightCols(np - r);
    const MatrixXd M = d.A_theta[j] * split[j].Y;  // 3 x r, full column rank
    Eigen::JacobiSVD<MatrixXd> svd(M, Eigen::ComputeFullU);
    split[j].U_perp = svd.matrixU().rightCols(3 - r);
    split[j].M_pinv = (M.transpose() * M).ldlt().solve(M.transpose());
    for (int k = 0; k < 3 - r; ++k) locked_rows.push_back(split[j].U_perp.col(k).transpose() * d.A_pose[j]);
  }

  // Admissible platform directions W: those every limb can follow.
  MatrixXd W = MatrixXd::Identity(3, 3);
  if (!locked_rows.empty()) {
    MatrixXd N(locked_rows.size(), 3);
    for (size_t i = 0; i < locked_rows.size(); ++i) N.row(i) = locked_rows[i];
    Eigen::JacobiSVD<MatrixXd> svd(N, Eigen::ComputeFullV);
    svd.setThreshold(kAnalysisRankTolerance);
    const int rank = static_cast<int>(svd.rank());
    W = svd.matrixV().rightCols(3 - rank);
    out.wrenches_unique = rank == N.rows();
  }
  const int dw = static_cast<int>(W.cols());
  out.platform_freedom = dw;

  // Reduced Hessian, block-arrowhead: limb blocks Hbb_j, border Hbw_j, corner Hww.
  MatrixXd Hww = W.transpose() * problem.hessian_pose_block(x, lambda) * W;
  MatrixXd S = Hww;
  double margin = std::numeric_limits<double>::infinity();
  bool limbs_regular = true;
  MatrixXd Hj(np, np);
  for (int j = 0; j < kNumLimbs; ++j) {
    problem.hessian_limb_block(j, lambda.segment<3>(3 * j), 1.0, d, Hj);
    const MatrixXd YG = split[j].Y * (-split[j].M_pinv * d.A_pose[j] * W);  // dtheta_j per unit w
    const MatrixXd HYG = Hj * YG;
    S += YG.transpose() * HYG;
    if (split[j].Z.cols() == 0) continue;
    const MatrixXd Hbb = split[j].Z.transpose() * Hj * split[j].Z;
    const MatrixXd Hbw = split[j].Z.transpose() * HYG;
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(Hbb);
    const Eigen::VectorXd ev = eig.eigenvalues();
    margin = std::min(margin, ev.minCoeff());
    if (ev.cwiseAbs().minCoeff() <= kAnalysisRankTolerance * ev.cwiseAbs().maxCoeff()) {
      limbs_regular = false;  // a limb with its tip held is neutrally stable
      continue;
    }
    // Hbw^T Hbb^-1 Hbw through the eigenbasis.
    const MatrixXd V = eig.eigenvectors().transpose() * Hbw;
    S -= V.transpose() * ev.cwiseInverse().asDiagonal() * V;
  }
  S = 0.5 * (S + S.transpose());
  // No admissible platform motion (dw = 0): the strips hold it rigidly, C = 0.
  out.has_compliance = dw == 0;
  if (dw > 0) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(S);
    margin = std::min(margin, eig.eigenvalues().minCoeff());
    const Eigen::VectorXd ev = eig.eigenvalues();
    // C is reported for unstable equilibria too (stable says which it is).
    if (limbs_regular && ev.cwiseAbs().minCoeff() > kAnalysisRankTolerance * ev.cwiseAbs().maxCoeff()) {
      out.compliance = W * eig.eigenvectors() * ev.cwiseInverse().asDiagonal() *
                       eig.eigenvectors().transpose() * W.transpose();
      out.has_compliance = true;
      if (dw == 3) out.stiffness = W * S * W.transpose();
    }
  }
  out.stability_margin = margin;
  out.stable = limbs_regular && margin > 0;
  return out;
}

namespace {

// The smallest eigenvalue of Z^T H Z, known to lie in (lo, hi] (count(lo) =
// 0, count(hi) = c_hi >= 1), to the tolerance 1e-10 |lambda| + floor (floor
// ~ 1e-14 ||H||_F: with axial springs ||H|| is 1e7 times the eigenvalues that
// matter, so a tolerance relative to ||H|| alone would be far too coarse). Bisection until
// it is alone in the bracket and the bracket is narrow, then inverse
// iteration on the KKT system at the shift lo (below it, so it converges to
// it), certified by counts at rho -+ tol; bisection to tol where that fails.
constexpr double kMarginRelativeTolerance = 1e-10;

bool smallest_tip_held_eigenvalue(LimbPencil& p, double lo, double hi, int c_hi, double floor, double* lambda) {
  const int n = p.H.size();
  bool polished = false;
  auto tolerance = [&](double v) { return kMarginRelativeTolerance * std::abs(v) + floor; };
  for (int it = 0; it < 400 && hi - lo > tolerance(std::min(std::abs(lo), std::abs(hi))); ++it) {
    if (!polished && c_hi == 1 && hi - lo <= 1e-3 * (std::abs(lo) + std::abs(hi)) + 1e3 * floor) {
      polished = true;  // once: if it fails, bisection goes on
      if (p.evaluate(lo)) {
        Eigen::VectorXd &x = p.x, &y = p.y, &Hy = p.Hy;  // the pencil's: no allocation once sized
        x.resize(n), y.resize(n), Hy.resize(n);
        for (int i = 0; i < n; ++i) x(i) = 1.0 + 0.5 * std::sin(1.7 * i + 0.3);
        double rho = hi, previous = std::numeric_limits<double>::infinity();
        for (int k = 0; k < 60; ++k) {
          y = x;
          p.ldlt.solve_in_place(y);
          const Eigen::Vector3d mu = p.solve_M(*p.A * y);  // M is indefinite here
          y.noalias() -= p.X * mu;  // now A y = 0
          x = y / y.norm();
          rho = p.rayleigh(x, Hy);
          if (std::abs(rho - previous) <= 1e-3 * tolerance(rho)) break;
          previous = rho;
        }
        const double tol = tolerance(rho);
        if (std::isfinite(rho) && p.evaluate_near(rho - tol, -0.1 * tol) && p.count == 0 &&
            p.evaluate_near(rho + tol, 0.1 * tol) && p.count >= 1) {
          *lambda = rho;
          return true;
        }
      }
    }
    const double mid = 0.5 * (lo + hi);
    if (!p.evaluate_near(mid, 1e-3 * (hi - lo))) return false;
    if (p.count == 0) {
      lo = p.shift;
    } else {
      hi = p.shift;
      c_hi = p.count;
    }
  }
  *lambda = 0.5 * (lo + hi);
  return hi - lo <= tolerance(std::min(std::abs(lo), std::abs(hi)));
}

bool analyze_structured(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
                        const Eigen::Matrix<double, 9, 1>& lambda, EquilibriumAnalysis* out) {
  const int np = problem.layout().np;
  if (np <= 3) return false;  // no tip-held motion: the dense code's trivial case
  // Per-thread workspace, reused between calls: at n = 5000 fresh buffers
  // (about 1 MB, each a new mmap) cost as much in page faults as the
  // analysis itself (measured).
  thread_local EnergyData d;
  thread_local std::array<LimbPencil, kNumLimbs> limbs;
  problem.size_data(&d, false);
  problem.evaluate_constraints(x, nullptr, d);

  Eigen::Matrix3d S = problem.hessian_pose_block(x, lambda);
  // Platform directions a straight limb forbids (fixed-size: no allocation).
  LockedRows locked_rows(0, 3);
  for (int j = 0; j < kNumLimbs; ++j) {
    LimbPencil& p = limbs[j];
    if (!p.prepare(problem, j, d, lambda.segment<3>(3 * j))) return false;
    if (p.rank == 2) {
      locked_rows.conservativeResize(locked_rows.rows() + 1, 3);
      locked_rows.bottomRows<1>() = p.locked_row();
    }
    if (!p.evaluate(0.0)) return false;
    p.definite_at_zero = p.count == 0;
    // dtheta_j = -H^-1 A^T M^-1 A_pose dw is the stationary tip-moved variation:
    // its energy is dw^T A_pose^T M^-1 A_pose dw.
    const auto M_ev = p.M_eigenvalues.head(p.rank).cwiseAbs();
    if (!(M_ev.minCoeff() > kAnalysisRankTolerance * M_ev.maxCoeff())) return false;
    Eigen::Matrix3d M_inv_A_pose;
    for (int c = 0; c < 3; ++c) M_inv_A_pose.col(c) = p.solve_M(p.A_pose.col(c));
    S += p.A_pose.transpose() * M_inv_A_pose;  // indefinite for an unstable limb
  }
  // Admissible platform directions W: those every limb can follow (the
  // dense reference's, from the same rows and tolerance).
  using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;
  PlatformBasis W;
  const bool wrenches_unique = admissible_platform_directions(locked_rows, kAnalysisRankTolerance, &W) == locked_rows.rows();
  const int dw = static_cast<int>(W.cols());
  S = 0.5 * (S + S.transpose()).eval();
  const SmallMatrix S_W = W.transpose() * S * W;
  Eigen::SelfAdjointEigenSolver<SmallMatrix> eig;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> ev;
  double margin = std::numeric_limits<double>::infinity();  // no platform motion: the limbs' alone
  if (dw > 0) {
    eig.compute(S_W);
    ev = eig.eigenvalues();
    margin = ev(0);
  }

  for (int j = 0; j < kNumLimbs; ++j) {
    LimbPencil& p = limbs[j];
    // Neutral where an eigenvalue lies within tau of 0: tau >= 1e-10 max|eigenvalue|,
    // so outside [-tau, tau] the dense test (1e-10 relative) says regular too.
    const double tau = kAnalysisRankTolerance * p.scale, floor = 1e-14 * p.scale;
    // (Where the platform cannot move, the margin is the limbs' alone: from
    // above every eigenvalue, ||H||_F.)
    const double t = std::isfinite(margin) ? std::max(margin, 2 * tau) : 1.01 * p.scale;
    if (!p.evaluate_near(t, floor)) return false;
    if (p.count == 0) continue;  // every eigenvalue >= t: neither neutral nor the margin
    // The bisection starts at 0 where no tip-held eigenvalue lies below it
    // (the count at 0 is known), not at -||H||: 37 factorisations instead
    // of 41 per analysis at n = 20.
    double lowest = 0;
    const double lo = p.definite_at_zero ? 0.0 : -1.01 * p.scale;
    if (!smallest_tip_held_eigenvalue(p, lo, p.shift, p.count, floor, &lowest)) return false;
    margin = std::min(margin, lowest);
    if (lowest <= tau) {
      int below = 0, above = 0;
      if (!p.evaluate(-tau)) return false;
      below = p.count;
      if (!p.evaluate(tau)) return false;
      above = p.count;
      if (below != above) return false;
    }
  }

  if (!std::isfinite(margin)) return false;  // no eigenvalue found at all: not a margin to report
  out->platform_freedom = dw;
  out->wrenches_unique = wrenches_unique;
  out->stability_margin = margin;
  out->stable = margin > 0;
  // No admissible platform motion: the strips hold it rigidly, C = 0.
  out->has_compliance = dw == 0;
  if (dw > 0 && ev.cwiseAbs().minCoeff() > kAnalysisRankTolerance * ev.cwiseAbs().maxCoeff()) {
    out->compliance = W * eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose() * W.transpose();
    out->has_compliance = true;
    if (dw == 3) out->stiffness = W * S_W * W.transpose();
  }
  out->structured = true;
  return true;
}

}  // namespace

EquilibriumAnalysis analyze_equilibrium(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
                                        const Eigen::Matrix<double, 9, 1>& lambda, AnalysisMethod method) {
  if (method == AnalysisMethod::kAutomatic) {
    EquilibriumAnalysis out;
    if (analyze_structured(problem, x, lambda, &out)) return out;
  }
  return analyze_equilibrium_dense(problem, x, lambda);
}

EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x,
                                          AnalysisMethod method) {
  EnergyEquilibrium energy(problem.manipulator(), problem.inputs(), problem.load());
  return analyze_equilibrium(energy, energy_variables(problem, x), tip_multipliers(problem, x), method);
}

EquilibriumAnalysis analyze_inverse_point(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  return analyze_forward_state(problem.forward_at(problem.inputs_of(y)), problem.forward_state_of(y));
}

}  // namespace ppcm
