// The three stable input sets at one pose that the redundancy and the
// load-deflection experiments share (the paper's Fig. 2 a-c): stiff both
// ways, soft both ways, stiff along y and soft along x.
#pragma once

#include <string>
#include <vector>

#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "progress.hpp"

namespace ppcm::experiments {

// The pose of the sets: the platform centred over the rail and horizontal,
// 0.8 L above it (the paper's Fig. 2), so that every strip is bent.
Pose redundancy_pose();

struct RedundancySet {
  int index = 0;             // 1, 2, 3 as in the paper
  std::string name;          // "stiff", "soft", "stiff-y-soft-x"
  std::string description;   // one line
  Inputs inputs = Inputs::Zero();
  ForwardResult equilibrium;  // the round trip: solved forward at `inputs`, zero load, analysed
  double stiffness_x = 0.0;  // 1 / C_xx [N/m]: the force along x per displacement along x
  double stiffness_y = 0.0;  // 1 / C_yy [N/m]
  double target_percentile_x = 0.0, target_percentile_y = 0.0;  // what the set was picked for [%]
  Pose pose_error = Pose::Zero();  // reached minus asked [m, rad]
};

struct RedundancySets {
  bool ok = false;
  std::string message;  // when not ok: which solve failed and how
  Pose pose = Pose::Zero();
  std::vector<RedundancySet> sets;  // the three, in the paper's order
  int samples = 0;         // equilibria sampled at the pose, within the limits
  int stable_samples = 0;  // of which stable by the analysis (the population the sets are picked from)
  double sampling_time_s = 0.0;
  // The attainable range over the stable samples [N/m].
  double stiffness_x_min = 0.0, stiffness_x_max = 0.0, stiffness_y_min = 0.0, stiffness_y_max = 0.0;
};

// Samples the redundancy at redundancy_pose() (cached per process, so both
// experiments share one sampling), picks the three sets and round-trips each.
RedundancySets compute_redundancy_sets(const Model& model, Progress* progress);

}  // namespace ppcm::experiments
