// The equilibria of the redundant inverse problem at a held pose, charted
// by the strips' tip wrenches (Bretl & McCarthy's idea: the wrench at one
// end of an elastic rod fixes its whole equilibrium shape).
//
// With the platform held, each clamp frame is known. Given a strip's tip
// wrench F_j, its joint equations K_p theta = J_p^T F_j are solved
// explicitly from the tip towards the base, one joint at a time (the
// moment at joint i depends only on the joints between it and the tip), and
// the base frame comes out: O(n), no iteration. The platform balance fixes
// F_3 = F_e - F_1 - F_2, so the chart's unknowns are z = (F_1, F_2)
// (spatial wrenches, as in ForwardEquilibrium). What remains of the
// equilibrium equations is that each base lies on its rail: three offsets,
// so the solution set is 3-D, the redundancy. Along it, the base position
// on the rail is q_j and the base angle gives psi_j.
#pragma once

#include <array>
#include <memory>

#include <Eigen/Core>

#include "ppcm/core/manipulator.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/core/se2.hpp"

namespace ppcm {

using ChartWrenches = Eigen::Matrix<double, 6, 1>;  // z = (F_1, F_2)

// One strip shot from its clamp with a given tip wrench.
struct LimbShot {
  Eigen::VectorXd passive;  // the passive joints, base to tip (chain order)
  double offset = 0.0;      // the base's distance from its rail line (left of the direction: +) [m]
  double along = 0.0;       // q: the base's position along the rail [m]
  double psi = 0.0;         // the revolute input, not wrapped (see shoot_limb) [rad]
  se2::Vec2 middle = se2::Vec2::Zero();  // the joint of segment n/2: where the strip bows [m]
  // d(offset, along, psi) / d(F, clamp): the spatial tip wrench (3), then
  // the clamp's position and tangent angle (3); rows in that order.
  Eigen::Matrix<double, 3, 6> J_shot = Eigen::Matrix<double, 3, 6>::Zero();
  // d passive / d(F, clamp), np x 6.
  Eigen::Matrix<double, Eigen::Dynamic, 6> J_passive;
};

struct ChartPoint {
  std::array<LimbShot, kNumLimbs> limbs;
  Eigen::Vector3d offsets = Eigen::Vector3d::Zero();
  Inputs inputs = Inputs::Zero();
  // d offsets / dz and d psi / dz (3 x 6 each).
  Eigen::Matrix<double, 3, 6> J_offsets_z, J_psi_z, J_along_z;
};

class WrenchChart {
 public:
  WrenchChart(std::shared_ptr<const Manipulator> manipulator, const Pose& pose, const Wrench& load);

  const Pose& pose() const { return pose_; }
  const Wrench& load() const { return load_; }
  const std::shared_ptr<const Manipulator>& manipulator() const { return manipulator_; }
  // The platform's spatial load F_e at the held pose (moment about the origin).
  const Eigen::Vector3d& spatial_load() const { return spatial_load_; }

  ChartPoint make_point() const;
  // Shoots every strip at z; the Jacobians only if with_jacobian. False if
  // z or the result is not finite.
  bool shoot(const ChartWrenches& z, bool with_jacobian, ChartPoint* point) const;

  // The Cartesian compliance C = d(x, y, phi) / d(fx, fy, mz) with the
  // inputs held, at a point of the solution set shot with its Jacobians:
  // the implicit derivative of "every base on its rail at its inputs", with
  // F_3 = F_e(pose, load) - F_1 - F_2. O(n) and one 9 x 9 solve, against
  // the dense analysis's O(n^3); the same C (tests). False where that
  // system is singular (C undefined, e.g. straight strips).
  bool compliance(const ChartPoint& point, Eigen::Matrix3d* C) const;

  // The unknowns of InverseEquilibrium (InverseLayout) at a shot point.
  Eigen::VectorXd inverse_unknowns(const ChartWrenches& z, const ChartPoint& point) const;
  // d y / d z at a point shot with its Jacobians (layout size x 6): how the
  // inverse unknowns move with the chart's wrenches, the pose held.
  Eigen::MatrixXd inverse_unknowns_jacobian(const ChartPoint& point) const;
  // z from InverseEquilibrium unknowns y.
  ChartWrenches wrenches_of(const Eigen::VectorXd& y) const;

  // Scales that make z dimensionless: forces in EI/L^2, moments in EI/L
  // (of the first strip), for the minimum-norm steps of a sampler.
  const ChartWrenches& wrench_scale() const { return wrench_scale_; }

 private:
  void shoot_limb(int j, const Eigen::Vector3d& F, bool with_jacobian, LimbShot* shot) const;

  std::shared_ptr<const Manipulator> manipulator_;
  Pose pose_;
  Wrench load_;
  Eigen::Vector3d spatial_load_;
  std::array<se2::SE2, kNumLimbs> clamps_;
  ChartWrenches wrench_scale_;
};

}  // namespace ppcm
