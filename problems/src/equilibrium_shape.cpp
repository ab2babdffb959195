#include "ppcm/problems/equilibrium_shape.hpp"

#include "ppcm/core/configuration.hpp"

namespace ppcm {

EquilibriumShape describe_equilibrium(const ForwardEquilibrium& problem, const Eigen::VectorXd& x) {
  const ForwardLayout& L = problem.layout();
  ForwardData data = problem.make_data();
  problem.evaluate(x, nullptr, nullptr, data);
  EquilibriumShape s;
  s.pose = x.segment<3>(L.pose());
  s.energy = -problem.load().dot(s.pose);
  for (int j = 0; j < kNumLimbs; ++j) {
    s.tip_wrenches[j] = problem.tip_wrench_about_tip(x, j, data);
    s.points[j] = strip_points(problem.chain(j), data.kin[j]);
    s.bending[j] = bending_direction(s.points[j]);
    const auto theta = x.segment(L.theta(j), L.np);
    s.energy += 0.5 * theta.dot(problem.chain(j).passive_stiffness.cwiseProduct(theta));
  }
  return s;
}

}  // namespace ppcm
