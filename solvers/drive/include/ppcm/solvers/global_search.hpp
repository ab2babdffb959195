// The global search of an inverse objective at one pose: one strategy above
// every local inverse backend (the stiffness objectives need it: dozens of
// local optima over the redundancy, in every working mode).
//
// 1. Sample the redundancy (redundancy_sampling.hpp, cached per pose): the
//    equilibria within the limits, across the working modes, each with its
//    compliance from the chart.
// 2. Rank the samples by the objective (from the compliance where the
//    objective is a function of it; those with an indefinite compliance are
//    unstable and left out).
// 3. Refine the best candidates, each stable (by the analysis) and at least
//    `distinct` apart in the inputs: Levenberg-Marquardt on the objective's
//    least-squares form in the chart, on the 3-D solution set (exact
//    Jacobians: the compliance sensitivity chained with the chart's dy/dz;
//    each step projected back onto the rails). Stop early when the
//    objective's request is met.
// 4. Unless met, finish the best with Newton's method in the chart (an
//    exact gradient, a differenced Hessian): quadratic where the
//    refinement's Gauss-Newton is linear, and a test of a local minimum.
// 5. Unless met, or the best is such a minimum within the limits (the
//    backend could only confirm it), polish the best few with the local
//    backend (its own test of optimality, and the input bounds).
// Only stable points are kept. The best wins: where the request cannot be
// met (a target stiffness out of reach), it is the nearest attainable one
// in the objective's own metric.
// A target is first sought in a quick sampling (the same seeds, a short
// walk: quick_nodes), steps 2-3 only; where it is met there, that is the
// answer, else the whole search follows. Most targets are met there (the
// study: about 3 in 4, and the median time per solve 6x lower).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/solvers/inverse_backend.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"

namespace ppcm {

struct GlobalSearchOptions {
  RedundancySamplingOptions sampling;
  // At most this many candidates refined. The search stops at the first
  // that meets the request, so more cost only where it is hard or not met
  // (the study, seeds 4 and 5: 16 met 49 and 46 of 50 targets, 64 met 50
  // and 47, with the same median time).
  int candidates = 64;
  int refine_iterations = 30;  // Levenberg-Marquardt iterations per candidate
  // Newton iterations in the chart from the best refined point (0: none).
  int newton_iterations = 20;
  int polish = 1;          // while unmet, the backend polishes this many of the best refined points
  // Whether the backend polishes a best point that step 4's Newton found
  // to be a local minimum on the solution set within the limits (inputs
  // on a limit included). It lands on the same point, at a cost: at
  // n = 1000 an Ipopt polish takes ~25 s (dense per-limb KKT blocks), the
  // chart's Newton ~0.1 s.
  bool polish_stationary = false;
  double distinct = 0.25;  // candidates this far apart in the input metric (q / L, psi) at least
  // A target (an objective whose request a point meets) is first looked
  // for in a quick sampling: the same seeds, walked for at most this many
  // moves (RedundancySamplingOptions::max_nodes). Where the request is met
  // there, that answer stands; otherwise the whole sampling follows. 0: off.
  int quick_nodes = 600;
  // The stiffness objectives' samplings are made on the same strips in this
  // many segments where the model has more (0: always on the model itself):
  // the tip wrenches chart both alike, and each candidate is projected onto
  // the model's own rails before it is analysed and refined. The sampling
  // then costs the same at every n.
  int sampling_segments = 40;
  // On such a coarse sampling the candidates are refined on the coarse
  // model first, and the best this many of them lifted onto the model's
  // rails and refined again there (at n = 1000, 64 refinements at full n
  // took ~2.2 s).
  int fine_candidates = 4;
  bool use_cache = true;
  // After it nothing new starts (sampling, refinement, polish): the best
  // stable point so far is returned with time_limit_reached. The local
  // backend has its own (InverseBackendOptions::deadline). None by default.
  Deadline deadline;

  bool validate(std::string* why) const;
};

struct GlobalSearchResult {
  // Of the model, or of its coarse version (coarse_sampling: samples' y are
  // then of that one's layout; their z and compliance carry over).
  std::shared_ptr<const RedundancySampling> sampling;
  bool coarse_sampling = false;
  int positive_samples = 0;  // samples with a positive definite compliance (necessary for stability, not sufficient)
  int refined = 0;         // candidates refined in the chart
  bool found = false;      // a stable point exists
  bool polished = false;   // the local backend ran
  bool polished_best = false;  // the best point came from its converged solve
  bool met = false;        // the objective's request holds there
  bool quick = false;      // the answer came from the quick sampling (sampling is that one)
  // The best point is a stationary point: of the chart's refinement (first
  // order), or where step 4 ran, a minimum by its Newton (second order).
  bool stationary = false;
  Eigen::VectorXd y;       // the best stable point
  double value = 0.0;      // the objective there
  EquilibriumAnalysis analysis;
  SolveReport local;       // the local backend's solve that gave y (else its first)
  bool time_limit_reached = false;  // the deadline cut the search short
  double time_s = 0.0;
};

// `local`: the backend of step 4 (null: no polish). `known`: equilibria at
// the pose the caller has (seeds of the sampling).
GlobalSearchResult search_globally(const InverseEquilibrium& problem, const InverseObjective& objective,
                                   InverseBackend* local, const GlobalSearchOptions& options,
                                   const std::vector<Eigen::VectorXd>& known = {});

}  // namespace ppcm
