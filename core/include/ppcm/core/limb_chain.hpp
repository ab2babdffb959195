// One limb as a serial chain (docs/model.md §3): the active prismatic q_j and
// revolute psi_j, then the strip discretised into n elastic revolute joints
// at the segment midpoints (principal-axes decomposition of the segment
// compliance), each optionally followed by an elastic axial prismatic joint.
// Constants only; the product-of-exponentials kinematics is in
// limb_kinematics.hpp.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "ppcm/core/model.hpp"
#include "ppcm/core/se2.hpp"

namespace ppcm {

enum class JointType { kRevolute, kPrismatic };

struct LimbChain {
  // Joint twists in the reference configuration (all joints zero: q = 0,
  // psi = 0, straight strip), spatial frame, ordered base to tip. Joints 0 and
  // 1 are the actuated q and psi; the rest are passive.
  std::vector<se2::Tangent> twists;
  std::vector<JointType> types;
  Eigen::VectorXd passive_stiffness;  // EI/l per revolute, EA/l per axial joint
  se2::SE2 tip_reference;             // tip frame (tangent angle) at zero joints
  double segment_length = 0.0;        // l = L/n
  double strip_length = 0.0;          // L

  static constexpr int kNumActuated = 2;
  int num_joints() const { return static_cast<int>(twists.size()); }
  int num_passive() const { return num_joints() - kNumActuated; }
};

LimbChain make_limb_chain(const Model& model, int limb);

// Index of the passive revolute joint of segment `segment` (0-based) within
// the passive joints, and whether a passive joint is a revolute one.
inline int passive_revolute_index(const Discretization& d, int segment) {
  return d.axial_compliance ? 2 * segment : segment;
}

// Tangent angle of the strip at its base for the given psi (docs/model.md §2).
double base_tangent_angle(const Rail& rail, double psi);

}  // namespace ppcm
