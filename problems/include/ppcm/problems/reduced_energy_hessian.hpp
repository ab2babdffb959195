// The reduced Hessian Z^T H Z of the energy form's Lagrangian over all its
// variables (joints and pose; Z an orthonormal basis of the closure's null
// space), held implicitly through the KKT matrix
//   K(s) = [H - s I, A^T; A, 0]
// and worked with in O(n) per shift s: per limb a LimbPencil (the LDL^T of
// H_j - s I and M_j = A_j (H_j - s I)^-1 A_j^T), then the platform's 3 x 3
// Schur complement
//   P(s) = H_pose - s I + sum_j A_pose,j^T M_j^-1 A_pose,j
// on the platform directions W that no straight strip locks. By Haynsworth's
// inertia additivity on K(s) (eliminating each limb's joints and
// multipliers, then the pose),
//   #(eigenvalues of Z^T H Z below s) = sum_j count_j(s) + neg(W^T P(s) W),
// and a solve with K(s) gives p = Z (Z^T H Z - s I)^-1 Z^T r, the joints'
// and pose's part of K(s) [p; nu] = [r; 0]. This is the energy descent's
// step (solvers/newton/energy_descent.cpp); the dense alternative, an
// eigendecomposition of Z^T H Z, is O(n^3) per step.
//
// A nearly straight strip (its tip moved along it by no joint to within
// sigma_3 / sigma_1 <= 1e-6 of A_j, where the analysis falls back to its
// dense reference) is taken as straight: its closure row along the strip
// bears on the platform alone, as for an exactly straight one. That moves
// A by at most 1e-6 of |A_j|: a nearby problem, which a descent step
// tolerates (the closure is restored after each step and its energy
// checked). Not where the locked rows then depend on each other (nearly
// parallel strips): the closure would lose a rank the real one has, and
// prepare() refuses unless asked not to. Next to such strips the counts near an eigenvalue
// may be off by one (reduced_energy_hessian.cpp: kGradedTolerance).
//
// Model / data: the problem and the point are the caller's; this holds the
// per-limb workspace, sized by prepare() and reused without allocation.
#pragma once

#include <array>

#include <Eigen/Core>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/limb_pencil.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

class ReducedEnergyHessian {
 public:
  // At the point z of d's last evaluate_constraints, with multipliers
  // lambda. False where a limb is not for the structured path
  // (LimbPencil::prepare: neither rank 3 nor a (nearly) straight strip's
  // rank 2) or has no tip-held motion (3 passive joints or fewer): the
  // dense path then.
  // nearly_parallel: take nearly straight strips as straight even where
  // their locked rows nearly depend on each other (see above): counts that
  // may then be one too high (one more eigenvalue below the shift, never
  // one fewer, in a review's simulations), for a caller with no better way.
  bool prepare(const EnergyEquilibrium& problem, const Eigen::VectorXd& z, const Multipliers& lambda,
               const EnergyData& d, bool nearly_parallel = false);

  // Factors K(s) and counts; false where a limb's factor is not to be
  // trusted, an M_j is singular or W^T P(s) W is within round-off of
  // singular (then s, not the answer, is the problem: move it a little).
  bool factor(double s);
  // The same at s, s + step, s + 2 step, s + 3 step, the first that can
  // be trusted: a caller that needs only some shift near s.
  bool factor_near(double s, double step) {
    for (int k = 0; k < 4; ++k)
      if (factor(s + k * step)) return true;
    return false;
  }
  int count() const { return count_; }    // eigenvalues of Z^T H Z below the last factor's shift
  double shift() const { return shift_; }
  // Every eigenvalue of Z^T H Z lies in [-bound, bound] (the sum of the
  // blocks' Frobenius norms bounds |H|).
  double bound() const { return bound_; }

  // p = Z (Z^T H Z - s I)^-1 Z^T r at the last successful factor (p is in
  // the closure's null space). r and p in the energy layout; p must not
  // alias r.
  void solve(const Eigen::VectorXd& r, Eigen::VectorXd* p);
  // Hv = H v (block diagonal: the limbs' blocks and the pose's).
  void multiply(const Eigen::VectorXd& v, Eigen::VectorXd* Hv) const;

  // A bracket lo < lambda_min <= hi of Z^T H Z's smallest eigenvalue,
  // given a shift `above` with count >= 1 (so lambda_min < above):
  // bisection on the counts until the bracket is within `relative`
  // |lambda| + floor and holds one eigenvalue, or cannot be narrowed
  // further (a cluster). False where no factor could be trusted.
  bool bracket_smallest(double above, double relative, double floor, double* lo, double* hi);
  // The unit eigenvector of the smallest eigenvalue by inverse iteration
  // at the shift lo (just below it, from bracket_smallest) and its
  // Rayleigh quotient v^T H v. False where K(lo) cannot be factored.
  // settled (if not null): the quotient settled to 1e-8 within 50
  // iterations; if not (a cluster at the shift) v is a mixture of its
  // modes: still a direction of that curvature, no eigenvector.
  bool lowest_mode(double lo, double floor, Eigen::VectorXd* v, double* rayleigh, bool* settled = nullptr);
  // The smallest eigenvalue and its unit mode with nothing known of them
  // (e.g. the critical mode at a fold; tested against the dense reduced
  // Hessian, test_path.cpp; the path's snap uses the fold's tangent): a shift above it by
  // decades up from 1e-9 bound(), bisection to 1e-3 of it or 1e-9 bound(),
  // inverse iteration from just below. Coarser than the counts' resolution
  // (1e-14 bound()) on purpose: within about 1e-12 bound() of an
  // eigenvalue the factors are round-off and refused (at a fold the
  // eigenvalue is 0 to round-off), and the mode needs only a shift far
  // nearer its eigenvalue than the next one's. False where no factor can
  // be trusted or the inverse iteration did not settle.
  bool smallest_eigenpair(Eigen::VectorXd* v, double* eigenvalue);

 private:
  const EnergyEquilibrium* problem_ = nullptr;
  std::array<LimbPencil, kNumLimbs> limbs_;
  Eigen::Matrix3d H_pose_;
  PlatformBasis W_;
  Eigen::Matrix<double, 3, 3> P_;  // W^T P(s) W in its leading dw x dw block
  int dw_ = 3, count_ = 0;
  double shift_ = 0, bound_ = 0;
  std::array<Eigen::VectorXd, kNumLimbs> y_;  // per-limb (H_j - s I)^-1 r_j
  Eigen::VectorXd u_, w_;                       // inverse iteration
};

}  // namespace ppcm
