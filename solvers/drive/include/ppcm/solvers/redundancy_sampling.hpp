// Samples of the whole redundancy at one pose: the equilibria within the
// limits, across the working modes, about evenly spaced in the inputs.
//
// Method (problems/wrench_chart.hpp gives the explicit O(n) shooting):
// - Seeds: points of wrench space z = (F_1, F_2) projected onto the
//   solution set (every base on its rail) by minimum-norm Gauss-Newton:
//   random ones on the scale EI/L^2, EI/L, the same with a large
//   self-stress of one pair of strips added (opposite wrenches that cancel
//   on the platform: strips pushing against each other), and the fitted
//   wrenches of beam-theory shapes bowed each way. The tip wrenches chart every strip
//   shape, so the seeds fall on the sheets of the solution set (working
//   modes, limb orders). Points the caller knows (a feasible point, a cached
//   sampling at a nearby pose) are seeds too.
// - Walk: from each seed, breadth first along the solution set: from each
//   point, moves that shift the inputs by `step` along three orthonormal
//   directions of the input metric (q in strip lengths, psi in rad), each a
//   few predictor steps in the tangent space projected back onto the rails.
//   The inputs, binned in cells of `step`, tell where the walk has been; two
//   equilibria at the same inputs (two working modes) are told apart by the
//   middles of their strips. (A grid in psi alone is no chart: near-straight
//   strips make it singular, docs/model.md §14.)
// - Every point within the limits is a sample, with its compliance from the
//   chart (O(n)); stability is left to whoever picks a sample (the dense
//   analysis costs ~25 chart compliances).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/core/manipulator.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/wrench_chart.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct RedundancySample {
  Eigen::VectorXd y;  // InverseEquilibrium unknowns (an exact equilibrium)
  ChartWrenches z;
  // The compliance from the chart (WrenchChart::compliance), and the
  // stiffness where C is positive definite (necessary for stability, not
  // sufficient: the strips' own stability is judged by the analysis).
  Eigen::Matrix3d compliance = Eigen::Matrix3d::Zero();
  std::optional<Eigen::Matrix3d> stiffness;
};

struct RedundancySamplingOptions {
  // Defaults: over 50 attainable target stiffnesses (benchmarks/
  // stiffness_study), step 0.6 with 200 seeds finds 49, step 0.8 44, step
  // 0.6 with 64 seeds 46: the search's refinement has wide basins, what it
  // needs is every region of the set visited.
  double step = 0.6;         // spacing in the inputs (q / L, psi [rad])
  int random_seeds = 200;    // wrench-space seeds projected onto the rails
  double seed_range = 3.0;   // their spread, in EI/L^2 and EI/L
  // Random seeds plus a self-stress of one pair of strips, its size
  // log-uniform from seed_range to stressed_range. Some stable targets of the
  // study have tip forces of 60-140 EI/L^2 that nearly cancel between two
  // strips. Over the study's seeds 1-5 (250 targets, 64 candidates) the
  // default meets 247 with these seeds and 242 without them.
  int stressed_seeds = 100;
  double stressed_range = 100.0;
  int max_nodes = 20000;     // bound on the projections
  unsigned seed = 1;         // of the random wrench seeds
  // Walks continue this far past the prismatic limits, and this over a
  // strip length past the revolute ones (a sheet may come back within
  // them), but only nodes within the limits are samples [m]. Some sheets
  // (strongly self-stressed strips, kinked against each other) lie within
  // the limits only in slivers along a face, and are reached from the rest
  // of the set only through the outside: at 0.05 (a third of a step) the
  // study above meets 48 of 50 at seed 1 and 44 at seed 2, at 0.1 49 and
  // 48 (median time per solve 20-30 % more, 90 % time 25-37 %), at 0.15
  // 49 and 49 (median ~45-70 % more).
  double limit_margin = 0.1;
  // False: the seeds only, each projected, no walk (how a sampling at a
  // nearby pose is moved to this one).
  bool walk = true;

  bool validate(std::string* why) const;
};

struct RedundancySampling {
  std::vector<RedundancySample> samples;  // within the limits, stable or not
  int seeds_on_rails = 0;                 // seeds that reached the solution set
  int node_solves = 0;      // projections tried
  int nodes_converged = 0;  // and converged
  double time_s = 0.0;
  bool reused = false;                    // seeded by a cached sampling at a nearby pose
  bool complete = true;                   // false: the deadline cut the seeding or the walk
};

// `known`: InverseEquilibrium unknowns of equilibria at this pose (seeds).
// After `deadline` no projection starts: what was found is returned, marked
// incomplete.
RedundancySampling sample_redundancy(const std::shared_ptr<const Manipulator>& manipulator, const Pose& pose,
                                     const Wrench& load, const RedundancySamplingOptions& options,
                                     const std::vector<Eigen::VectorXd>& known = {}, const Deadline& deadline = {});

// The same through a process-wide cache keyed by the model, the pose, the
// load and the options: a repeated request returns the stored sampling; a
// request at a pose near a stored one (same model, load and options, within
// 0.02 L and 0.05 rad) moves that one's samples there (each projected onto
// the new pose's solution set, no walk, no random seeds).
// Thread-safe. At most `capacity` samplings are kept (least recently used
// dropped); an incomplete one (cut by the deadline) is not kept.
std::shared_ptr<const RedundancySampling> cached_redundancy(const std::shared_ptr<const Manipulator>& manipulator,
                                                            const Pose& pose, const Wrench& load,
                                                            const RedundancySamplingOptions& options,
                                                            const std::vector<Eigen::VectorXd>& known = {},
                                                            const Deadline& deadline = {});
void clear_redundancy_cache();
constexpr int kRedundancyCacheCapacity = 16;

}  // namespace ppcm
