// The constants of one manipulator, built once and shared by const reference
// (Pinocchio's Model, as opposed to the problems' Data workspaces): the
// model, its three limb chains and the mean strip length that scales the
// objectives. Every problem object at any inputs, load or pose shares one.
#pragma once

#include <array>
#include <memory>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/model.hpp"

namespace ppcm {

struct Manipulator {
  Model model;
  std::array<LimbChain, kNumLimbs> chains;
  int passive_joints_per_limb = 0;
  double characteristic_length = 0.0;  // mean strip length [m]
};

// Builds the chains once; throws what make_limb_chain throws.
std::shared_ptr<const Manipulator> make_manipulator(const Model& model);

}  // namespace ppcm
