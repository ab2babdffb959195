// Re-solving an inverse objective along a path of poses at control rate
// (target-stiffness or max-stiffness while the platform moves): each pose
// warm-started from the previous answer.
//
// The first pose is solved by solve_inverse (the global search for the
// stiffness objectives). At each next pose, the previous answer's tip
// wrenches are projected onto that pose's solution set (the wrench chart)
// and refined there by Levenberg-Marquardt on the objective's least-squares
// form (the global search's refinement). A request met there (a target
// stiffness reached) is the answer; otherwise (an objective that only
// ranks, like max-stiffness, or a target out of reach here) the local
// backend polishes from that point, with the input bounds the refinement
// does not slide along. A pose whose warm answer fails (unstable, outside
// the limits, no round trip, a request still not met) falls back to
// solve_inverse. Every answer is
// solved forward at its inputs (the round trip) before it is reported.
#pragma once

#include <memory>
#include <vector>

#include "ppcm/solvers/inverse_solve.hpp"

namespace ppcm {

struct TrackedPose {
  SolveReport report;  // converged when the point is stable, round-trips and meets the request
  Inputs inputs = Inputs::Zero();
  double objective_value = 0.0;  // NaN where the cold solve could not evaluate it
  bool warm = false;      // refined from the previous answer (false: solve_inverse)
  bool polished = false;  // and then polished by the local backend
  Pose pose_error = Pose::Zero();
  Eigen::VectorXd y;   // inverse unknowns
};

struct InverseTrackingOptions {
  InverseSolveOptions cold;    // for the first pose and the fallbacks
  int refine_iterations = 20;  // Levenberg-Marquardt iterations per pose
  double pose_tolerance = 1e-8;
};

// One pose after another, keeping the previous answer (a control loop).
class InverseTracker {
 public:
  InverseTracker(const Model& model, const Wrench& load, const InverseTrackingOptions& options = {});
  ~InverseTracker();
  // Throws std::invalid_argument for an objective without a least-squares form.
  TrackedPose step(const Pose& pose, const InverseObjective& objective);

 private:
  struct Workspace;
  std::unique_ptr<Workspace> w_;
};

// objectives[k] at poses[k] (e.g. a target stiffness that changes along the
// path). Throws std::invalid_argument for an objective without a
// least-squares form, or counts that differ.
std::vector<TrackedPose> track_inverse(const Model& model, const std::vector<Pose>& poses, const Wrench& load,
                                       const std::vector<const InverseObjective*>& objectives,
                                       const InverseTrackingOptions& options = {});
// One objective at every pose.
std::vector<TrackedPose> track_inverse(const Model& model, const std::vector<Pose>& poses, const Wrench& load,
                                       const InverseObjective& objective, const InverseTrackingOptions& options = {});

}  // namespace ppcm
