#include <cmath>

#include "ppcm/core/model.hpp"

namespace ppcm {

Model default_model() {
  Model m;  // strips, rails, drive and discretisation default to docs/model.md §12
  m.attachments = {Eigen::Vector2d(-0.04, 0.0), Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.04, 0.0)};
  m.clamp_angles = {0.0, 0.0, 0.0};
  m.prismatic_limits = {-0.20, 0.20};
  m.revolute_limits = {-2.0 * M_PI / 3.0, 2.0 * M_PI / 3.0};
  return m;
}

}  // namespace ppcm
