#include "ppcm/problems/limb_pencil.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace ppcm {

bool LimbPencil::prepare(const EnergyEquilibrium& problem, int j, const EnergyData& d,
                         const Eigen::Vector3d& lambda_j, double straight_ratio) {
  const int np = problem.layout().np;
  lu_valid_ = false;
  Eigen::Matrix3d U;
  rank = structured_rank(d.A_theta[j], &U, straight_ratio);
  if (rank == 0) return false;
  A_pose = d.A_pose[j];
  if (rank == 3) {
    A = &d.A_theta[j];
  } else {
    A_rotated.noalias() = U * d.A_theta[j];
    A_rotated.row(2).setZero();  // |u_3^T A| <= 1e-12 |A|: the dense paths' rank 2 too
    A = &A_rotated;
    A_pose = U * d.A_pose[j];
  }
  limb_hessian_generators(d.kin[j], lambda_j.head<2>(), problem.chain(j).passive_stiffness, 1.0, &H);
  ldlt.resize(np, H.rank());
  X.resize(np, 3);
  scale = H.frobenius_norm();
  return scale > 0;
}

bool LimbPencil::evaluate(double s) {
  lu_valid_ = false;
  if (!tip_held_solve(H, *A, s, &ldlt, &X, &M)) return false;
  M_eigenvalues.setZero();
  if (rank == 3)
    M_eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M, Eigen::EigenvaluesOnly).eigenvalues();
  else
    M_eigenvalues.head<2>() =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(M.topLeftCorner<2, 2>(), Eigen::EigenvaluesOnly).eigenvalues();
  if (!M_eigenvalues.allFinite()) return false;
  count = ldlt.negative_pivots() + static_cast<int>((M_eigenvalues.head(rank).array() > 0).count()) - rank;
  shift = s;
  return count >= 0;
}

Eigen::Vector3d LimbPencil::solve_M(const Eigen::Vector3d& v) const {
  if (!lu_valid_) {
    if (rank == 3)
      lu3_.compute(M);
    else
      lu2_.compute(M.topLeftCorner<2, 2>());
    lu_valid_ = true;
  }
  if (rank == 3) return lu3_.solve(v);
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  out.head<2>() = lu2_.solve(v.head<2>());
  return out;
}

int admissible_platform_directions(const LockedRows& locked_rows, double tolerance, PlatformBasis* W) {
  *W = Eigen::Matrix3d::Identity();
  if (locked_rows.rows() == 0) return 0;
  Eigen::JacobiSVD<LockedRows> svd(locked_rows, Eigen::ComputeFullV);
  svd.setThreshold(tolerance);
  const int rank = static_cast<int>(svd.rank());
  *W = svd.matrixV().rightCols(3 - rank);
  return rank;
}

}  // namespace ppcm
