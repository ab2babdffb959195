// What an equilibrium looks like, as the interface reports it: the pose, the
// tip wrenches (world components, moment about the tip), the strips' shapes,
// the bending signature and the potential energy. Computed once from a
// forward state, so that output never rebuilds a problem.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "ppcm/problems/forward_equilibrium.hpp"

namespace ppcm {

struct EquilibriumShape {
  Pose pose = Pose::Zero();
  std::array<Wrench, kNumLimbs> tip_wrenches{};
  std::array<std::vector<se2::Vec2>, kNumLimbs> points;  // base, joint points, tip
  std::array<int, kNumLimbs> bending{};                  // docs/model.md §11, +-1 or 0
  // V = sum 1/2 theta^T K_p theta - (fx x + fy y + mz phi) [J] (docs/model.md §11).
  double energy = 0.0;
};

EquilibriumShape describe_equilibrium(const ForwardEquilibrium& problem, const Eigen::VectorXd& x);

}  // namespace ppcm
