// The attainable stiffness at one pose: per Cartesian direction, the least
// and the greatest stiffness over the stable actuations within the limits,
// and the inputs that reach them.
//
// The stiffness along a direction d is 1 / (d^T C d) for d scaled to unit
// length in (m, m, rad): N/m along x or y, N m/rad about phi (mixed units for
// a mixed direction). Both extremes come from one sampling of the redundancy
// (redundancy_sampling.hpp, shared with the global inverse search):
// - the greatest: the global search with `max-stiffness` along d (samples
//   ranked, the best candidates refined in the chart, the best polished by
//   ipopt);
// - the least: the stable sample of least stiffness along d. (The infimum
//   is often 0, reached only at the stability boundary where the direction
//   becomes a buckling mode; the least stable sample says how far the
//   stable set goes.)
// Each extreme is then solved forward at its inputs from its own state (the
// round trip) and reported from that solve.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/global_search.hpp"

namespace ppcm {

struct StiffnessExtreme {
  double stiffness = 0.0;  // along the direction
  Inputs inputs = Inputs::Zero();
  ForwardResult equilibrium;  // the round trip at the inputs
};

struct DirectionRange {
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  // unit, (m, m, rad)
  bool found = false;
  StiffnessExtreme least, greatest;
};

struct StiffnessRangeOptions {
  // Four candidates per direction: the greatest stiffness has no early
  // stop, and its refinements (nonzero residuals) are the cost here.
  GlobalSearchOptions search = [] {
    GlobalSearchOptions o;
    o.candidates = 4;
    return o;
  }();
  double pose_tolerance = 1e-8;  // the round trips must reach the pose to this [m, rad]
  // When it passes, the directions not yet done are not found and the
  // status is kTimeLimit (those done keep their extremes). None by default.
  Deadline deadline;
};

struct StiffnessRangeResult {
  SolveReport report;  // converged when every direction has both extremes, round-tripped; or kTimeLimit
  std::vector<DirectionRange> directions;
  std::shared_ptr<const RedundancySampling> sampling;
  int positive_samples = 0;
};

// directions: each a nonzero finite 3-vector (throws std::invalid_argument
// naming the bad one). Uses the cached sampling of the pose.
StiffnessRangeResult stiffness_range(const Model& model, const Pose& pose, const Wrench& load,
                                     const std::vector<Eigen::Vector3d>& directions,
                                     const StiffnessRangeOptions& options = {});

// The stiffness along the unit direction d of compliance C: 1 / (d^T C d).
double stiffness_along(const Eigen::Matrix3d& compliance, const Eigen::Vector3d& unit_direction);

}  // namespace ppcm
