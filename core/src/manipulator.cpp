#include "ppcm/core/manipulator.hpp"

namespace ppcm {

std::shared_ptr<const Manipulator> make_manipulator(const Model& model) {
  auto m = std::make_shared<Manipulator>();
  m->model = model;
  for (int j = 0; j < kNumLimbs; ++j) {
    m->chains[j] = make_limb_chain(model, j);
    m->characteristic_length += model.strips[j].length / kNumLimbs;
  }
  m->passive_joints_per_limb = model.passive_joints_per_limb();
  return m;
}

}  // namespace ppcm
