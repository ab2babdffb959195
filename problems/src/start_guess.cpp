#include "ppcm/problems/start_guess.hpp"

#include <cmath>

#include <Eigen/LU>

#include "ppcm/core/configuration.hpp"

namespace ppcm {

Eigen::VectorXd guess_state(const ForwardEquilibrium& problem, const Pose& pose) {
  // Each strip gets the linear curvature profile kappa(s) = a + b s of small-
  // deflection beam theory that turns it from its base tangent to its clamp
  // tangent and offsets it sideways onto the clamp point (an S-curve for a
  // pure offset). The chord shortening is left to the solver.
  const Model& m = problem.model();
  const ForwardLayout& L = problem.layout();
  Eigen::VectorXd x = problem.straight_state(pose);
  for (int j = 0; j < kNumLimbs; ++j) {
    const double len = m.strips[j].length;
    const double a0 = base_tangent_angle(m.rails[j], revolute_input(problem.inputs(), j));
    const se2::SE2 clamp = clamp_frame(m, j, pose);
    const double turn = std::remainder(clamp.angle - a0, 2 * M_PI);
    const se2::Vec2 base = m.rails[j].origin + prismatic_input(problem.inputs(), j) * m.rails[j].direction;
    const double offset = se2::cross(se2::unit(a0), clamp.t - base);  // to the left of the base tangent
    // a L + b L^2/2 = turn, a L^2/2 + b L^3/6 = offset
    Eigen::Matrix2d M;
    M << len, len * len / 2, len * len / 2, len * len * len / 6;
    const Eigen::Vector2d ab = M.inverse() * Eigen::Vector2d(turn, offset);
    const int n = m.discretization.segments;
    const double l = len / n;
    for (int i = 0; i < n; ++i)
      x(L.theta(j) + passive_revolute_index(m.discretization, i)) = l * (ab(0) + ab(1) * (i + 0.5) * l);
  }
  return x;
}

void add_bow(const ForwardEquilibrium& problem, const std::array<int, 3>& signs, Eigen::VectorXd* x,
             double amplitude) {
  const Discretization& d = problem.model().discretization;
  const double eps = amplitude / d.segments;
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < d.segments; ++i)
      (*x)(problem.layout().theta(j) + passive_revolute_index(d, i)) +=
          signs[j] * eps * std::cos(2 * M_PI * (i + 0.5) / d.segments);
}

}  // namespace ppcm
