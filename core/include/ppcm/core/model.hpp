// The constants of a 3-PRFlex manipulator (docs/model.md §12): geometry, materials,
// limits, drive and discretisation. Plain data, no workspace: the solvers keep
// their own Data.
#pragma once

#include <array>
#include <Eigen/Core>

namespace ppcm {

inline constexpr int kNumLimbs = 3;

struct StripProperties {
  double length = 0.25;            // L [m]
  double width = 0.010;            // w [m]
  double thickness = 0.0005;       // t [m]
  double youngs_modulus = 206e9;   // E [Pa]

  double area() const { return width * thickness; }
  double second_moment() const { return width * thickness * thickness * thickness / 12.0; }
  double bending_stiffness() const { return youngs_modulus * second_moment(); }  // EI
  double axial_stiffness() const { return youngs_modulus * area(); }             // EA
};

struct Rail {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  // unit length once validated
};

struct Range {
  double min = 0.0;
  double max = 0.0;
  bool contains(double v) const { return v >= min && v <= max; }
};

struct Discretization {
  int segments = 20;               // n per strip
  bool axial_compliance = false;   // add an axial prismatic joint per segment
};

struct DifferentialDrive {
  double wheel_radius = 0.015;     // R [m]
  double passive_radius = 0.010;   // r [m]
};

struct Model {
  std::array<StripProperties, kNumLimbs> strips;
  std::array<Rail, kNumLimbs> rails;
  std::array<Eigen::Vector2d, kNumLimbs> attachments;  // a_j in the platform frame
  std::array<double, kNumLimbs> clamp_angles{};        // beta_j
  Range prismatic_limits;
  Range revolute_limits;
  DifferentialDrive drive;
  Discretization discretization;

  // Passive joints per limb: one revolute per segment, plus one axial
  // prismatic per segment when the axial compliance is on.
  int passive_joints_per_limb() const {
    return discretization.segments * (discretization.axial_compliance ? 2 : 1);
  }
};

// The embedded default of docs/model.md §12.
Model default_model();

// Inputs (q1, psi1, q2, psi2, q3, psi3) and the platform pose and load.
using Inputs = Eigen::Matrix<double, 6, 1>;
using Pose = Eigen::Vector3d;   // (x, y, phi)
using Wrench = Eigen::Vector3d; // (fx, fy, mz)

inline double prismatic_input(const Inputs& u, int limb) { return u(2 * limb); }
inline double revolute_input(const Inputs& u, int limb) { return u(2 * limb + 1); }

}  // namespace ppcm
