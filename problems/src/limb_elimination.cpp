#include "ppcm/problems/limb_elimination.hpp"

namespace ppcm {

void LimbElimination::prepare(const LimbChain& chain, const LimbKinematics& kin, const Eigen::Vector3d& F) {
  chain_ = &chain;
  kin_ = &kin;
  const auto& J = kin.spatial_jacobian;
  a_.resize(J.cols());
  for (int i = 0; i < J.cols(); ++i) a_(i) = F.head<2>().dot(se2::perp(J.col(i).head<2>()));
}

}  // namespace ppcm
