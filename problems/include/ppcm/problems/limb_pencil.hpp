// One limb's tip-held problem of the energy form at a shift s, in O(n): the
// LDL^T of H_j - s I (H_j the limb's Lagrangian Hessian block, diagonal plus
// semi-separable, chain_hessian.hpp), X = (H_j - s I)^-1 A^T and M = A X
// (A = dc_j/dtheta_j). The number of eigenvalues of Z^T H_j Z below s (Z an
// orthonormal basis of null(A), so Z^T (H - s I) Z = Z^T H Z - s I) is
//   neg(H - s I) + pos(M) - rank(A)
// (Sylvester and Haynsworth on the KKT matrix [H - s I, A^T; A, 0]).
// A straight strip without axial joints has rank(A) = 2: A is then taken
// with its rows rotated (structured_rank) and its last row, the strip's
// rigid direction, zero, so that M's last row and column are zero and its
// leading 2 x 2 block is the reduced problem's; that direction's closure
// row then bears on the platform alone (`locked_row`).
// Shared by the structured analysis (equilibrium_analysis.cpp) and the
// reduced energy Hessian of the energy descent (reduced_energy_hessian.hpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>

#include "ppcm/problems/chain_hessian.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"

namespace ppcm {

struct LimbPencil {
  const Eigen::Matrix<double, 3, Eigen::Dynamic>* A = nullptr;
  Eigen::Matrix<double, 3, Eigen::Dynamic> A_rotated;  // U A, last row zeroed (rank 2 only)
  Eigen::Matrix3d A_pose;  // dc_j/dpose, its rows rotated as A's
  int rank = 3;
  SemiseparableMatrix H;
  SemiseparableLdlt ldlt;
  Eigen::Matrix<double, Eigen::Dynamic, 3> X;
  Eigen::Matrix3d M;
  Eigen::Vector3d M_eigenvalues;  // of M's leading rank x rank block (the rest 0)
  double scale = 0;  // ||H||_F: bounds every eigenvalue
  double shift = 0;  // of the last successful evaluate
  int count = 0;     // eigenvalues of Z^T H Z below shift
  bool definite_at_zero = false;  // the count at shift 0 was 0: no eigenvalue below 0
  Eigen::VectorXd x, y, Hy;       // the inverse iteration's vectors

 private:
  mutable bool lu_valid_ = false;  // M's LU below is of the last evaluate's M
  mutable Eigen::PartialPivLU<Eigen::Matrix3d> lu3_;
  mutable Eigen::PartialPivLU<Eigen::Matrix2d> lu2_;

 public:

  // Limb j at the point of d's last evaluate_constraints, with its tip
  // wrench lambda_j: the rank and rotation of A, the Hessian's generators,
  // the buffers sized (no allocation once they fit). False where A is of
  // neither rank 3 nor a straight strip's rank 2, or H is zero: the dense
  // paths decide then. Factors nothing. straight_ratio: structured_rank's
  // (a caller that takes nearly straight strips as straight passes more).
  bool prepare(const EnergyEquilibrium& problem, int j, const EnergyData& d, const Eigen::Vector3d& lambda_j,
               double straight_ratio = kStraightRankRatio);
  // Platform direction the strip forbids (rank 2 only): A_pose's last row.
  Eigen::RowVector3d locked_row() const { return A_pose.row(2); }

  // Factors at shift s and counts; false where the factor is not to be
  // trusted (SemiseparableLdlt::factorize) or M is not finite.
  bool evaluate(double s);
  // M^-1 v on the rows A has (the rest 0). M's LU is taken at the first
  // call after evaluate and kept for the next ones (not thread-safe: a
  // pencil is one thread's workspace).
  Eigen::Vector3d solve_M(const Eigen::Vector3d& v) const;
  // A shift where the factor is round-off is moved a little (bisection and
  // certification only need some shift near s).
  bool evaluate_near(double s, double step) {
    for (int k = 0; k < 4; ++k)
      if (evaluate(s + k * step)) return true;
    return false;
  }
  // Rayleigh quotient of x (in null(A)) under H.
  double rayleigh(const Eigen::VectorXd& x, Eigen::VectorXd& Hx) const {
    H.multiply(x, Hx);
    return x.dot(Hx) / x.squaredNorm();
  }
};

// The stability analysis' relative singular-value (or eigenvalue)
// threshold for "this direction is not moved" or "neutral": far above
// round-off (1e-16) and far below any bend the model resolves. The
// reduced Hessian takes its platform directions with it too, so that the
// two agree on which are admissible.
inline constexpr double kAnalysisRankTolerance = 1e-10;

// The platform directions that every limb can follow: an orthonormal basis
// W (3 x dw) of the null space of the rows the straight strips lock
// (singular values above `tolerance` relative count as rank). Returns the
// locked rows' rank; fewer than rows() means a self-stress is possible.
using LockedRows = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kNumLimbs, 3>;
using PlatformBasis = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3>;
int admissible_platform_directions(const LockedRows& locked_rows, double tolerance, PlatformBasis* W);

}  // namespace ppcm
