// Start states for the forward equilibrium that a solver can converge from.
#pragma once

#include <array>

#include <Eigen/Core>

#include "ppcm/problems/forward_equilibrium.hpp"

namespace ppcm {

// A start state for a guessed pose: each strip with the linear curvature of
// beam theory that meets its clamp's tangent and lateral offset; no wrenches.
Eigen::VectorXd guess_state(const ForwardEquilibrium& problem, const Pose& pose);

// Adds to *x a first-buckling-mode bow of each strip (curvature ~ cos(2 pi
// s / L), which leaves the tip pose almost unchanged), signs[j] choosing
// strip j's side and `amplitude` the turn in rad over the strip: small
// (0.02) to leave the symmetric straight state on a chosen side of the
// bifurcation of docs/model.md §14; large (0.5) to start a compressed strip on one
// of its buckled sides.
void add_bow(const ForwardEquilibrium& problem, const std::array<int, 3>& signs, Eigen::VectorXd* x,
             double amplitude);

// The eight sign patterns of the three strips' bows.
inline constexpr std::array<std::array<int, 3>, 8> kBowPatterns{{{1, 1, 1}, {-1, -1, -1}, {1, -1, 1}, {-1, 1, -1},
                                                                  {1, 1, -1}, {-1, -1, 1}, {1, -1, -1}, {-1, 1, 1}}};

}  // namespace ppcm
