#include "ppcm/solvers/stiffness_targets.hpp"

#include <random>

#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {

std::vector<AttainableTarget> attainable_targets(const Model& model, int count, unsigned seed) {
  std::mt19937 rng(seed);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const auto manipulator = make_manipulator(model);
  const ForwardLayout FL{model.passive_joints_per_limb()};
  std::vector<AttainableTarget> targets;
  while (int(targets.size()) < count) {
    Inputs u;
    for (int i = 0; i < 6; ++i) {
      const Range& r = i % 2 == 0 ? model.prismatic_limits : model.revolute_limits;
      u(i) = uniform(r.min, r.max);
    }
    const Wrench load(uniform(-1, 1), uniform(-3, 0.5), uniform(-0.02, 0.02));
    const ForwardResult r = solve_forward(manipulator, u, load, {});
    if (!r.report.converged() || !r.analysis.stable || !r.analysis.stiffness) continue;
    targets.push_back({r.state.segment<3>(FL.pose()), load, *r.analysis.stiffness, u});
  }
  return targets;
}

}  // namespace ppcm
