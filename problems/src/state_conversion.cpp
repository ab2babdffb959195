#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

Eigen::VectorXd energy_variables(const ForwardEquilibrium& problem, const Eigen::VectorXd& x) {
  const ForwardLayout& L = problem.layout();
  Eigen::VectorXd xe(3 * L.np + 3);
  xe.head(3 * L.np) = x.head(3 * L.np);
  xe.tail<3>() = x.segment<3>(L.pose());
  return xe;
}

Multipliers tip_multipliers(const ForwardEquilibrium& problem, const Eigen::VectorXd& x) {
  ForwardData data = problem.make_data();
  problem.evaluate(x, nullptr, nullptr, data);
  Multipliers lambda;
  for (int j = 0; j < kNumLimbs; ++j) lambda.segment<3>(3 * j) = problem.tip_wrench_about_tip(x, j, data);
  return lambda;
}

Eigen::VectorXd forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& xe,
                              const Multipliers& lambda) {
  const ForwardLayout& L = problem.layout();
  Eigen::VectorXd x = problem.straight_state(xe.tail<3>());
  x.head(3 * L.np) = xe.head(3 * L.np);
  ForwardData data = problem.make_data();
  problem.evaluate(x, nullptr, nullptr, data);  // tip positions
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector3d w = lambda.segment<3>(3 * j);
    x.segment<3>(L.wrench(j)) << w(0), w(1), w(2) + se2::cross(data.kin[j].tip.t, w.head<2>());
  }
  return x;
}

}  // namespace ppcm
