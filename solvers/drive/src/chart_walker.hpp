// Moving on the solution set of the wrench chart (problems/wrench_chart.hpp),
// {z : every base on its rail}: projecting onto it and stepping along it.
// Shared by the redundancy sampling and the chart refinement of the global
// search (solvers/drive only).
#pragma once

#include <Eigen/Core>

#include "ppcm/problems/wrench_chart.hpp"

namespace ppcm::drive_detail {

// Projection tolerance on the offsets, in strip lengths (near round-off for
// the positions of a 0.25 m strip summed over its joints).
constexpr double kOnRailsTolerance = 1e-11;
// The same for the intermediate points of a move along the set: the
// Gauss-Newton converges quadratically, so from 1e-7 one more iteration
// reaches kOnRailsTolerance at the end of the move.
constexpr double kIntermediateTolerance = 1e-7;
// Largest step in the scaled wrenches (EI/L^2, EI/L): the shooting map is
// strongly nonlinear beyond a few units.
constexpr double kMaxScaledStep = 2.0;

class ChartWalker {
 public:
  explicit ChartWalker(const WrenchChart& chart);

  // Minimum-norm Gauss-Newton in the scaled wrenches onto the solution set
  // (the nearest point of it, to first order), with backtracking. Leaves
  // point() shot at z with its Jacobians. False if it does not get there.
  // `offsets`: onto the set where the bases are that far off their rails
  // instead (a homotopy's intermediate sets; m).
  bool project(ChartWrenches* z, int max_iterations = 10, double tolerance = kOnRailsTolerance,
               const Eigen::Vector3d& offsets = Eigen::Vector3d::Zero());

  // At point(): an orthonormal basis (6 x 3) of the solution set's tangent
  // space in the scaled wrenches, and d inputs / d scaled wrenches in the
  // input metric (q in strip lengths, psi in rad; 6 x 6).
  Eigen::Matrix<double, 6, 3> tangent_basis() const;
  Eigen::Matrix<double, 6, 6> input_jacobian() const;

  // Three orthonormal directions (6 x 3, input metric) in which the inputs
  // can move along the solution set at point().
  Eigen::Matrix<double, 6, 3> input_directions() const;

  // From z on the solution set, moves along it until the inputs have moved
  // by du (input metric) to within `tolerance`: predictor steps in the
  // tangent space (capped at kMaxScaledStep, halved where a projection
  // fails), each projected back. Where the inputs follow the wrenches
  // slowly (stiff configurations) this takes several steps. False if it
  // cannot; then z is where it got to.
  bool move_inputs(ChartWrenches* z, const Eigen::Matrix<double, 6, 1>& du, double tolerance, int max_steps = 12);

  const ChartPoint& point() const { return point_; }
  const WrenchChart& chart() const { return chart_; }

 private:
  const WrenchChart& chart_;
  ChartPoint point_, trial_;
  double length_;
};

}  // namespace ppcm::drive_detail
