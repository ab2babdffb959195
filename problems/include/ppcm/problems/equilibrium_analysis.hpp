// Cartesian stiffness, compliance and stability of an equilibrium, derived
// analytically from the energy form (docs/model.md §6-§8): no finite differences.
//
// Method. The admissible variations (dtheta, dpose) satisfy A dx = 0 (the
// linearised closure). Per limb, split dtheta_j into the part that moves the
// tip (range of A_j^T) and the part that does not (null space Z_j). The
// reduced Hessian of the Lagrangian is then block-arrowhead: one block per
// limb with its tip held (Z_j^T H_j Z_j) and a border on the admissible
// platform directions W. By Haynsworth's inertia additivity it is positive
// definite iff every limb block and the Schur complement S on W are. The
// compliance is C = W S^-1 W^T; directions that no admissible variation can
// move (straight inextensible strips) are missing from W, so C is singular
// there and K = C^-1 is undefined.
//
// Two implementations of the same quantities (AnalysisMethod):
//  - structured (the default, O(n) per limb, chain_hessian.hpp): each limb's
//    Hessian H_j is diagonal plus semi-separable, factored as LDL^T without
//    pivoting. The limb's Schur term is G^T (A_j H_j^-1 A_j^T)^-1 G (three
//    solves; Haynsworth: equal to the dense Y/Z elimination where H_j and
//    Z_j^T H_j Z_j are regular), the inertia of the tip-held block is
//      neg(Z^T H Z) = neg(H) + pos(A H^-1 A^T) - 3
//    (Sylvester and Haynsworth on the KKT matrix [H A^T; A 0]), and the
//    margin's limb eigenvalues come from counting them below a shift
//    (the same formula on H - s I), bisection and inverse iteration on the
//    KKT system, certified by two counts to 1e-10 |margin| + 1e-14 ||H_j||_F.
//    A straight strip without axial joints (the home configuration) has a
//    closure of rank 2: no joint moves its tip along it. Its rows are then
//    rotated so that the third, that direction, is zero (structured_rank),
//    the formulas take the other two (- 2 instead of - 3), and the direction
//    locks the platform's motions along it, from which W is taken as the
//    dense path takes it.
//  - dense (the reference): QR of A_theta_j, null-space bases, dense reduced
//    Hessians and their eigendecompositions; O(n^3).
// The structured path falls back to the dense one (EquilibriumAnalysis::
// structured = false) where its shortcuts are not valid: a limb whose
// A_theta_j is nearly rank-deficient (sigma_min / sigma_max <= 1e-6, but
// its least direction's row not round-off: a nearly straight strip) or of
// rank 1, a pivot of H_j at shift 0 that is round-off (see
// SemiseparableLdlt::factorize), a singular A_j H_j^-1 A_j^T on the rows
// kept, or a tip-held block with an eigenvalue within 1e-10 ||H_j||_F of
// zero (neutral: the dense code's own test decides).
#pragma once

#include <optional>

#include <Eigen/Core>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

struct EquilibriumAnalysis {
  Eigen::Matrix3d compliance = Eigen::Matrix3d::Zero();  // d(x, y, phi) / d(fx, fy, mz)
  // False where C is not defined (`compliance` is then zero): the reduced
  // stiffness is singular, or a limb with its tip held is neutrally stable.
  bool has_compliance = false;
  std::optional<Eigen::Matrix3d> stiffness;               // when C is regular
  bool stable = false;
  // Smallest eigenvalue among the limbs' tip-held reduced Hessians and the
  // platform Schur complement (orthonormal bases; N m/rad for joint
  // directions): positive iff stable.
  double stability_margin = 0.0;
  // False where the tip wrenches are not determined by the equilibrium
  // (a self-stress is possible, e.g. parallel straight strips).
  bool wrenches_unique = true;
  int platform_freedom = 3;  // dimension of the admissible platform motions
  bool structured = false;   // computed by the O(n) path (false: the dense reference)
};

enum class AnalysisMethod {
  kAutomatic,  // structured, falling back to dense where it is not valid
  kDense,      // the dense reference only
};

// x: energy-form variables at an equilibrium; lambda: the tip wrenches
// (moment about the tip), 3 per limb.
EquilibriumAnalysis analyze_equilibrium(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
                                        const Eigen::Matrix<double, 9, 1>& lambda,
                                        AnalysisMethod method = AnalysisMethod::kAutomatic);
// The dense reference (same as method = kDense).
EquilibriumAnalysis analyze_equilibrium_dense(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
                                              const Eigen::Matrix<double, 9, 1>& lambda);

// The analysis of a forward state (forward layout), through the energy form.
EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x,
                                          AnalysisMethod method = AnalysisMethod::kAutomatic);
// The analysis of the equilibrium held by the inverse unknowns y.
EquilibriumAnalysis analyze_inverse_point(const InverseEquilibrium& problem, const Eigen::VectorXd& y);

}  // namespace ppcm
