// Target stiffnesses attainable by construction, for studies and tests (a
// test problem that carries its own reference): the K of a stable loaded
// equilibrium at random inputs, to be asked at its own pose with its own
// load. The inputs are kept, to say how far an answer lies from them; a
// solver is not given them.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "ppcm/core/model.hpp"

namespace ppcm {

struct AttainableTarget {
  Pose pose;
  Wrench load;
  Eigen::Matrix3d stiffness;
  Inputs inputs;  // hidden from the solver
};

// Inputs uniform within the limits and a load with |fx| <= 1 N,
// -3 <= fy <= 0.5 N, |mz| <= 0.02 N m (std::mt19937 with `seed`), kept when
// the forward solve from home converges to a stable equilibrium with a
// regular stiffness.
std::vector<AttainableTarget> attainable_targets(const Model& model, int count, unsigned seed);

}  // namespace ppcm
