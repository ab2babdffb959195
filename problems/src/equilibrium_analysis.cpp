#include "ppcm/problems/equilibrium_analysis.hpp"

#include "ppcm/problems/state_conversion.hpp"

#include <algorithm>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

namespace ppcm {

namespace {
// Relative singular-value threshold for "this direction is not moved": far
// above round-off (1e-16) and far below any bend the model resolves.
constexpr double kRankTolerance = 1e-10;
}  // namespace

EquilibriumAnalysis analyze_equilibrium(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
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
    qr.setThreshold(kRankTolerance);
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
    svd.setThreshold(kRankTolerance);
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
    if (ev.cwiseAbs().minCoeff() <= kRankTolerance * ev.cwiseAbs().maxCoeff()) {
      limbs_regular = false;  // a limb with its tip held is neutrally stable
      continue;
    }
    // Hbw^T Hbb^-1 Hbw through the eigenbasis.
    const MatrixXd V = eig.eigenvectors().transpose() * Hbw;
    S -= V.transpose() * ev.cwiseInverse().asDiagonal() * V;
  }
  S = 0.5 * (S + S.transpose());
  if (dw > 0) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(S);
    margin = std::min(margin, eig.eigenvalues().minCoeff());
    const Eigen::VectorXd ev = eig.eigenvalues();
    // C is reported for unstable equilibria too (stable says which it is).
    if (limbs_regular && ev.cwiseAbs().minCoeff() > kRankTolerance * ev.cwiseAbs().maxCoeff()) {
      out.compliance = W * eig.eigenvectors() * ev.cwiseInverse().asDiagonal() *
                       eig.eigenvectors().transpose() * W.transpose();
      if (dw == 3) out.stiffness = W * S * W.transpose();
    }
  }
  out.stability_margin = margin;
  out.stable = limbs_regular && margin > 0;
  return out;
}

EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x) {
  EnergyEquilibrium energy(problem.manipulator(), problem.inputs(), problem.load());
  return analyze_equilibrium(energy, energy_variables(problem, x), tip_multipliers(problem, x));
}

EquilibriumAnalysis analyze_inverse_point(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  return analyze_forward_state(problem.forward_at(problem.inputs_of(y)), problem.forward_state_of(y));
}

}  // namespace ppcm
