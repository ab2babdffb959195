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
#pragma once

#include <Eigen/Core>

#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

// Fills C (3x3) at y; if G and gradient are not null, also gradient =
// d<G, C>/dy (size of the inverse layout). Returns false where M is singular
// (C is then not a smooth function of y: straight strips, a singular
// equilibrium).
bool compliance_sensitivity(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                            const Eigen::Matrix3d* G, Eigen::VectorXd* gradient);

}  // namespace ppcm
