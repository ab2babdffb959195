#include "redundancy_sets.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm::experiments {

Pose redundancy_pose() { return Pose(0.0, 0.2, 0.0); }

namespace {

// The p-th percentile (0..100) of sorted values, linearly interpolated.
double percentile(const std::vector<double>& sorted, double p) {
  const double r = p / 100.0 * double(sorted.size() - 1);
  const std::size_t i = std::min(sorted.size() - 1, std::size_t(std::floor(r)));
  const std::size_t j = std::min(sorted.size() - 1, i + 1);
  return sorted[i] + (r - double(i)) * (sorted[j] - sorted[i]);
}

struct Candidate {
  Eigen::VectorXd y;
  double log_kx = 0.0, log_ky = 0.0;
};

}  // namespace

// How the sets are chosen. Each set is defined by two directions at once
// ("stiff along y AND soft along x"), which no single max-stiffness objective
// states, and a target-stiffness needs a full 3 x 3 target we would have to
// invent. So the sets are picked from the library's sampling of the whole
// redundancy (redundancy_sampling.hpp, the same one the global inverse search
// and stiffness_range rank): among the samples that are stable by the
// analysis, the one nearest in (log K_x, log K_y), K = 1 / C_ii, to the 90th
// (stiff) or 10th (soft) percentile of the stable population along each axis.
// Not the extremes: the least stiffness lies at the stability boundary (its
// infimum is 0: a buckling mode, which snaps under the first newton of load),
// and the greatest is one isolated optimum; the paper's sets are ordinary,
// well-inside configurations that carry 6 N. Each pick is then round-tripped
// (solved forward at its inputs from its own state) and reported from that.
RedundancySets compute_redundancy_sets(const Model& model, Progress* progress) {
  RedundancySets out;
  out.pose = redundancy_pose();
  const auto manipulator = make_manipulator(model);
  const InverseEquilibrium problem(manipulator, out.pose, Wrench::Zero());

  if (progress) progress->start("redundancy: sampling the solution set at the pose", 0);
  // The global search's defaults but for the self-stressed seeds: the sets
  // stand for the paper's actuations, strips that do not push against each
  // other (and were picked so before those seeds existed).
  RedundancySamplingOptions sampling_options;
  sampling_options.stressed_seeds = 0;
  const auto sampling = cached_redundancy(manipulator, out.pose, Wrench::Zero(), sampling_options);
  if (progress) progress->finish();
  out.samples = int(sampling->samples.size());
  out.sampling_time_s = sampling->time_s;

  // Stability by the dense analysis (the chart's positive compliance is
  // necessary, not sufficient).
  if (progress) progress->start("redundancy: stability of the samples", long(sampling->samples.size()));
  std::vector<Candidate> stable;
  for (const RedundancySample& s : sampling->samples) {
    if (progress) progress->tick();
    if (!s.stiffness) continue;
    const EquilibriumAnalysis a = analyze_inverse_point(problem, s.y);
    if (!a.stable || !a.has_compliance || !(a.compliance(0, 0) > 0) || !(a.compliance(1, 1) > 0)) continue;
    stable.push_back({s.y, -std::log(a.compliance(0, 0)), -std::log(a.compliance(1, 1))});
  }
  if (progress) progress->finish();
  out.stable_samples = int(stable.size());
  if (stable.size() < 3) {
    std::ostringstream os;
    os << "the redundancy sampling at the pose (" << out.pose.transpose() << ") found " << out.samples
       << " equilibria, " << stable.size() << " stable: too few to pick three sets";
    out.message = os.str();
    return out;
  }
  std::vector<double> lx, ly;
  for (const Candidate& c : stable) lx.push_back(c.log_kx), ly.push_back(c.log_ky);
  std::sort(lx.begin(), lx.end());
  std::sort(ly.begin(), ly.end());
  out.stiffness_x_min = std::exp(lx.front()), out.stiffness_x_max = std::exp(lx.back());
  out.stiffness_y_min = std::exp(ly.front()), out.stiffness_y_max = std::exp(ly.back());

  struct Spec {
    const char* name;
    const char* description;
    double px, py;
  };
  const Spec specs[3] = {{"stiff", "stiff along x and y", 90, 90},
                         {"soft", "soft along x and y", 10, 10},
                         {"stiff-y-soft-x", "stiff along y, soft along x", 10, 90}};
  const auto newton = make_forward_backend("newton");
  const double pose_tolerance = 1e-8;  // as solve_inverse's round trip [m, rad]
  for (int k = 0; k < 3; ++k) {
    const Spec& spec = specs[k];
    const double tx = percentile(lx, spec.px), ty = percentile(ly, spec.py);
    std::vector<std::pair<double, int>> order;
    for (int i = 0; i < int(stable.size()); ++i)
      order.push_back({std::hypot(stable[i].log_kx - tx, stable[i].log_ky - ty), i});
    std::sort(order.begin(), order.end());
    // The nearest whose round trip holds (the first, in practice); a few
    // more are tried so that one bad sample does not end the experiment.
    std::ostringstream failures;
    bool found = false;
    for (int tries = 0; tries < std::min<int>(5, int(order.size())) && !found; ++tries) {
      const Eigen::VectorXd& y = stable[order[tries].second].y;
      RedundancySet set;
      set.index = k + 1;
      set.name = spec.name;
      set.description = spec.description;
      set.target_percentile_x = spec.px, set.target_percentile_y = spec.py;
      set.inputs = problem.inputs_of(y);
      set.equilibrium = round_trip(problem, y, *newton, /*require_stable=*/true);
      const ForwardResult& r = set.equilibrium;
      if (!r.report.converged() || !r.has_equilibrium() || !r.analysis.stiffness || !r.analysis.has_compliance) {
        failures << " sample " << order[tries].second << ": " << to_string(r.report.status) << " ("
                 << r.report.message << ");";
        continue;
      }
      set.pose_error = r.shape->pose - out.pose;
      if (!(set.pose_error.lpNorm<Eigen::Infinity>() <= pose_tolerance)) {
        failures << " sample " << order[tries].second << ": reached the pose only to "
                 << set.pose_error.lpNorm<Eigen::Infinity>() << ";";
        continue;
      }
      set.stiffness_x = 1.0 / r.analysis.compliance(0, 0);
      set.stiffness_y = 1.0 / r.analysis.compliance(1, 1);
      out.sets.push_back(set);
      found = true;
    }
    if (!found) {
      out.message = std::string("set ") + std::to_string(k + 1) + " (" + spec.name +
                    "): the forward round trip failed at the nearest stable samples:" + failures.str();
      return out;
    }
  }
  out.ok = true;
  return out;
}

}  // namespace ppcm::experiments
