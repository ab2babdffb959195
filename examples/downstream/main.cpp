// One forward equilibrium of the default model through ppcm's public API:
// given inputs and a load on the platform, its pose. Exits 1 when no
// equilibrium is found.
#include <iostream>

#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"

int main() {
  const ppcm::Model model = ppcm::default_model();
  ppcm::Inputs inputs;  // (q1, psi1, q2, psi2, q3, psi3) [m, rad]
  inputs << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
  const ppcm::Wrench load(1.0, -2.0, 0.05);  // (fx, fy, mz) [N, N m]

  // The defaults: `newton`, by continuation from the straight configuration.
  const ppcm::ForwardSolveOptions options;
  const ppcm::ForwardResult result = ppcm::solve_forward(model, inputs, load, options);
  if (!result.has_equilibrium()) {
    std::cerr << "no equilibrium: " << result.report.message << '\n';
    return 1;
  }
  const ppcm::Pose& pose = result.shape->pose;  // (x, y, phi) [m, rad]
  std::cout.precision(10);
  std::cout << "pose " << pose(0) << ' ' << pose(1) << ' ' << pose(2) << '\n';
  std::cout << "solver " << result.report.solver << ", " << result.report.message << '\n';
  return 0;
}
