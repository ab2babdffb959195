// The Cartesian compliance as a smooth function of the inverse unknowns y,
// and the exact gradient of any function of it (for the stiffness-shaping
// objectives of the inverse problem).
//
// With x = (theta, pose), the energy-form Lagrangian Hessian H (from the
// multipliers lambda(y): the tip wrenches about the tip) and the closure
// Jacobian A, the KKT matrix M = [[H, A^T], [A, 0]] gives
//   C(y) = B^T [M^-1]_xx B          (B selects the pose rows),
// which equals EquilibriumAnalysis::compliance at an equilibrium where M is
// regular (bent strips). Its derivative follows from dM^-1 = -M^-1 dM M^-1:
// with W = M^-1 [B; 0] and G = df/dC,
//   df/dy_k = -<W G W^T, dM/dy_k>,
// where dM/dy_k needs the third derivatives of the tip position (closed form
// for the planar chain). No finite differences.
//
// Two ways to W, one contraction (issue 11, item 2):
//  - structured (the default, O(n)): block elimination of the KKT system,
//    limb by limb. Each limb's H_j is diagonal plus semi-separable
//    (chain_hessian.hpp); with X_j = H_j^-1 A_j^T (three O(n) solves) and
//    M_j = A_j X_j (3 x 3), the pose block is S = H_pp + sum A_pj^T M_j^-1 A_pj,
//    C = S^-1, W_lambda_j = M_j^-1 A_pj C and W_theta_j = -X_j W_lambda_j.
//    Where a limb's factor has a tiny pivot, A_j loses rank (straight
//    strips) or M_j or S is near-singular, the dense path decides; for a
//    derivative (the gradient, the Jacobian D) only up to 300 segments.
//    Beyond, such a point is refused (false): a dense LU there takes
//    seconds per call, and the stiffness search's refinement asked for one
//    at every step near a nearly straight strip. C alone is still answered;
//  - dense (the reference): LU of the equilibrated M, O(n^3).
// The contraction needs P = W G W^T only through its "shells" (sums along
// the chain, limb_kinematics.hpp), O(n) from the n x 3 blocks of W.
#pragma once

#include <functional>

#include <Eigen/Core>

#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

// Fills C (3x3) at y; if G and gradient are not null, also gradient =
// d<G, C>/dy (size of the inverse layout). Returns false where M is singular
// (C is then not a smooth function of y: straight strips, a singular
// equilibrium), and, for a gradient with more than 300 segments, where only
// the dense path could answer. method = kDense: the dense reference only,
// at any size.
bool compliance_sensitivity(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                            const Eigen::Matrix3d* G, Eigen::VectorXd* gradient,
                            AnalysisMethod method = AnalysisMethod::kAutomatic);

// The same with a weight that depends on C itself (the stiffness
// objectives' G is a function of K = C^-1), from one KKT solve: weight(C, &G)
// is called with the symmetric C once it is known. False, with C filled, if
// the weight refuses (or is empty while a gradient is asked for). The weight
// runs inside the solve's per-thread workspace: it must not call these
// functions itself.
using ComplianceWeight = std::function<bool(const Eigen::Matrix3d& C, Eigen::Matrix3d* G)>;
bool compliance_sensitivity(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                            const ComplianceWeight& weight, Eigen::VectorXd* gradient,
                            AnalysisMethod method = AnalysisMethod::kAutomatic);

// C and, if D is not null, dC/dy (9 x layout size; row a + 3b is dC_ab/dy,
// vec(C) column-major), from one solve of the KKT system: d<G, C>/dy =
// vec(G)^T D for any G. False where compliance_sensitivity is. structured
// (if not null): whether the O(n) path answered (false: the dense one).
bool compliance_jacobian(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                         Eigen::MatrixXd* D, AnalysisMethod method = AnalysisMethod::kAutomatic,
                         bool* structured = nullptr);

}  // namespace ppcm
