#include "ppcm/solvers/global_search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "chart_refinement.hpp"
#include "chart_walker.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/wrench_chart.hpp"

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;
using drive_detail::ChartWalker;
using drive_detail::newton_in_chart;
using drive_detail::refine_in_chart;
using drive_detail::value_at;

}  // namespace

bool GlobalSearchOptions::validate(std::string* why) const {
  if (!sampling.validate(why)) return false;
  std::ostringstream os;
  if (candidates < 1) os << "candidates must be >= 1, got " << candidates;
  else if (refine_iterations < 0) os << "refine_iterations must be >= 0, got " << refine_iterations;
  else if (newton_iterations < 0) os << "newton_iterations must be >= 0, got " << newton_iterations;
  else if (polish < 0) os << "polish must be >= 0, got " << polish;
  else if (quick_nodes < 0) os << "quick_nodes must be >= 0, got " << quick_nodes;
  else if (sampling_segments < 0) os << "sampling_segments must be >= 0, got " << sampling_segments;
  else if (fine_candidates < 1) os << "fine_candidates must be >= 1, got " << fine_candidates;
  else if (!(distinct >= 0)) os << "distinct must be >= 0, got " << distinct;
  else return true;
  *why = os.str();
  return false;
}

namespace {

// The same strips in `segments` segments.
std::shared_ptr<const Manipulator> coarse_manipulator(const Manipulator& m, int segments) {
  Model model = m.model;
  model.discretization.segments = segments;
  return make_manipulator(model);
}

// A coarse point's wrenches onto this model's rails, by a homotopy: its
// strips shot here put the bases off their rails by the two
// discretisations' difference, and the bases are brought back in
// kLiftSteps steps, each projection starting near the set it ends on. One
// minimum-norm projection of the whole offset can end on another sheet of
// the set (psi1 moved by 2.5 rad, measured at n = 500 from n = 40).
// Where a step of the homotopy fails, the one projection from z, as before.
bool lift_onto_rails(ChartWalker& walker, ChartWrenches* z) {
  constexpr int kLiftSteps = 4;
  const ChartWrenches z0 = *z;
  if (!walker.project(z, 0, HUGE_VAL)) return false;  // z shot as it is
  const Eigen::Vector3d off = walker.point().offsets;
  bool followed = true;
  for (int k = 1; k < kLiftSteps && followed; ++k)
    followed = walker.project(z, 10, drive_detail::kIntermediateTolerance, (1.0 - double(k) / kLiftSteps) * off);
  if (followed && walker.project(z, 30)) return true;
  *z = z0;
  return walker.project(z, 30);
}

// The first stage of the refinement on a coarse sampling: the candidates
// (distinct, stable), in rank order, each analysed and refined on the
// coarse model itself, where a refinement costs ~n_coarse / n of one here.
// Returns them with their refined wrenches (and their samples), by refined
// value; it stops at one that meets the objective's request there. The
// fine stage lifts the best few onto this model's rails and refines them
// again, from near their optimum.
struct CoarselyRefined {
  RedundancySample refined;
  int index;  // the sample it was refined from
};
std::vector<CoarselyRefined> refine_coarsely(const InverseEquilibrium& problem, const InverseObjective& objective,
                                              const GlobalSearchOptions& options, const RedundancySampling& sampling,
                                              const std::vector<int>& ranked, int* refined) {
  const auto m = coarse_manipulator(*problem.manipulator(), options.sampling_segments);
  const InverseEquilibrium coarse(m, problem.pose(), problem.load());
  const WrenchChart chart(m, problem.pose(), problem.load());
  ChartWalker walker(chart);
  std::vector<std::pair<double, CoarselyRefined>> staged;
  std::vector<Inputs> chosen;
  for (const int index : ranked) {
    if (int(chosen.size()) >= options.candidates || options.deadline.passed()) break;
    const RedundancySample& s = sampling.samples[index];
    bool near = false;
    for (const Inputs& c : chosen)
      near |= scaled_inputs(c - s.y.head<6>(), m->characteristic_length).lpNorm<Eigen::Infinity>() < options.distinct;
    if (near || !analyze_inverse_point(coarse, s.y).stable) continue;
    chosen.push_back(s.y.head<6>());
    RedundancySample r = s;
    double f;
    if (!objective.value_at_compliance(s.compliance, &f)) continue;
    if ((objective.forms() & kLeastSquares) && options.refine_iterations > 0) {
      ++*refined;
      refine_in_chart(coarse, objective, walker, options.refine_iterations, &r.z);
      double fr;
      if (chart.compliance(walker.point(), &r.compliance) && objective.value_at_compliance(r.compliance, &fr) &&
          fr < f) {
        r.y = chart.inverse_unknowns(r.z, walker.point());
        f = fr;
      } else {
        r = s;
      }
    }
    staged.push_back({f, {std::move(r), index}});
    if (objective.states_request() && objective.met(f, nullptr)) break;
  }
  std::stable_sort(staged.begin(), staged.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<CoarselyRefined> out;
  for (auto& [f, r] : staged) out.push_back(std::move(r));
  return out;
}

// Steps 2-5 on one sampling (already in out.sampling); `polish`: how many
// refined points the backend may polish.
void search_samples(const InverseEquilibrium& problem, const InverseObjective& objective, InverseBackend* local,
                    const GlobalSearchOptions& options, int polish, GlobalSearchResult& out) {
  const auto& manipulator = problem.manipulator();
  const double length = manipulator->characteristic_length;
  const auto out_of_time = [&] {
    if (!options.deadline.passed()) return false;
    out.time_limit_reached = true;
    return true;
  };
  const WrenchChart chart(manipulator, problem.pose(), problem.load());
  ChartWalker walker(chart);
  // 2. The samples by the objective.
  struct Ranked {
    double value;  // the rank (rank_at_compliance, or the objective)
    int index;
  };
  std::vector<Ranked> ranked;
  for (int i = 0; i < int(out.sampling->samples.size()); ++i) {
    const RedundancySample& s = out.sampling->samples[i];
    out.positive_samples += s.stiffness.has_value();
    double f;
    const bool ok = objective.uses_stiffness() ? s.stiffness && objective.rank_at_compliance(s.compliance, &f)
                                               : objective.evaluate(problem, s.y, &f, nullptr);
    if (ok && std::isfinite(f)) ranked.push_back({f, i});
  }
  std::sort(ranked.begin(), ranked.end(), [](const Ranked& a, const Ranked& b) { return a.value < b.value; });
  // Where the objective ranks samples by another measure than its value,
  // the candidates alternate between the two orders (each finds basins the
  // other misses).
  if (objective.uses_stiffness()) {
    std::vector<Ranked> by_value;
    for (const Ranked& r : ranked)
      if (double f; objective.value_at_compliance(out.sampling->samples[r.index].compliance, &f))
        by_value.push_back({f, r.index});
    std::sort(by_value.begin(), by_value.end(), [](const Ranked& a, const Ranked& b) { return a.value < b.value; });
    std::vector<Ranked> merged;
    std::vector<char> taken(out.sampling->samples.size(), 0);
    for (size_t k = 0; k < std::max(ranked.size(), by_value.size()); ++k)
      for (const std::vector<Ranked>* list : {&ranked, &by_value})
        if (k < list->size() && !taken[(*list)[k].index]) {
          taken[(*list)[k].index] = 1;
          merged.push_back((*list)[k]);
        }
    ranked = std::move(merged);
  }

  const auto consider = [&](const Eigen::VectorXd& y, double f, const EquilibriumAnalysis& a, bool stationary) {
    if (out.found && !(f < out.value)) return;
    out.stationary = stationary;
    out.found = true;
    out.y = y;
    out.value = f;
    out.analysis = a;
    out.met = objective.states_request() && objective.met(f, nullptr);
  };

  // 3. Refine the best distinct stable candidates in the chart. On a
  // coarse sampling first on the coarse model (refine_coarsely), then the
  // best fine_candidates of those here.
  const bool least_squares = (objective.forms() & kLeastSquares) != 0;
  // Each candidate, and (coarse) its sample to lift where the refined
  // point does not lift within the limits (an optimum on a limit lifts
  // onto the fine rails a little past it).
  std::vector<std::pair<const RedundancySample*, const RedundancySample*>> queue;
  std::vector<CoarselyRefined> staged;
  int limit = options.candidates;
  if (out.coarse_sampling) {
    std::vector<int> order;
    for (const Ranked& r : ranked) order.push_back(r.index);
    staged = refine_coarsely(problem, objective, options, *out.sampling, order, &out.refined);
    for (const CoarselyRefined& r : staged) queue.push_back({&r.refined, &out.sampling->samples[r.index]});
    limit = options.fine_candidates;
  } else {
    for (const Ranked& r : ranked) queue.push_back({&out.sampling->samples[r.index], nullptr});
  }
  std::vector<std::pair<double, Eigen::VectorXd>> polish_from;  // refined stable points by value
  std::vector<Inputs> chosen;
  for (auto [sample, fallback] : queue) {
    if (out.met || int(chosen.size()) >= limit || out_of_time()) break;
    bool near = false;
    for (const Inputs& c : chosen)
      near |= scaled_inputs(c - sample->y.head<6>(), length).lpNorm<Eigen::Infinity>() < options.distinct;
    if (near) continue;
    RedundancySample lifted;
    if (out.coarse_sampling) {  // the coarse point's wrenches, onto this model's rails
      // The projection may move the inputs (past a limit, or to another
      // sheet): the tests on them again.
      bool within = false;
      for (const RedundancySample* from : {sample, fallback}) {
        lifted.z = from->z;
        within = lift_onto_rails(walker, &lifted.z) &&
                 inputs_within_limits(manipulator->model, chart.inverse_unknowns(lifted.z, walker.point()).head<6>());
        if (within) break;
      }
      if (!within) continue;
      lifted.y = chart.inverse_unknowns(lifted.z, walker.point());
      for (const Inputs& c : chosen)
        near |= scaled_inputs(c - lifted.y.head<6>(), length).lpNorm<Eigen::Infinity>() < options.distinct;
      if (near || !chart.compliance(walker.point(), &lifted.compliance)) continue;
      sample = &lifted;
    }
    const RedundancySample& s = *sample;
    const Inputs u0 = s.y.head<6>();
    const EquilibriumAnalysis a0 = analyze_inverse_point(problem, s.y);
    if (!a0.stable) continue;
    chosen.push_back(u0);
    if (double f0; objective.uses_stiffness() ? objective.value_at_compliance(s.compliance, &f0)
                                               : objective.evaluate(problem, s.y, &f0, nullptr)) {
      consider(s.y, f0, a0, false);
      if (!least_squares || options.refine_iterations == 0) polish_from.push_back({f0, s.y});
    }
    if (!least_squares || options.refine_iterations == 0) continue;
    ++out.refined;
    ChartWrenches z = s.z;
    bool stationary = false;
    refine_in_chart(problem, objective, walker, options.refine_iterations, &z, &stationary);
    const Eigen::VectorXd y = chart.inverse_unknowns(z, walker.point());
    double f;
    if (!value_at(problem, objective, chart, walker.point(), y, &f)) continue;
    if (out.found && !(f < out.value)) continue;
    const EquilibriumAnalysis a = analyze_inverse_point(problem, y);
    if (a.stable) {
      consider(y, f, a, stationary);
      polish_from.push_back({f, y});
    }
  }

  // 4. Newton in the chart from the best, while the request is not met.
  // Its verdict replaces the refinement's (a first-order test only).
  bool minimum = false;  // the Newton ended at a minimum
  if (out.found && !out.met && options.newton_iterations > 0 && !out_of_time()) {
    ChartWrenches z = chart.wrenches_of(out.y);
    bool stationary = false;
    if (std::isfinite(newton_in_chart(problem, objective, walker, options.newton_iterations, &z, &stationary))) {
      const Eigen::VectorXd y = chart.inverse_unknowns(z, walker.point());
      double f;
      // Not above the best by more than the noise of two evaluations of one
      // optimum (the refinement's and the Newton's differ by ~1e-11
      // relative at n = 100): a minimum by the Newton is worth that much.
      if (value_at(problem, objective, chart, walker.point(), y, &f) &&
          f <= out.value + 1e-9 * std::abs(out.value) + 1e-15) {
        const EquilibriumAnalysis a = analyze_inverse_point(problem, y);
        if (a.stable) {
          out.found = false;  // replaces the best even at an equal value: its verdict stands
          consider(y, f, a, stationary);
          minimum = stationary;
          polish_from.push_back({f, y});
        }
      }
    }
  }

  // 5. The local backend's own optimum from the best refined points (it
  // has the input bounds, which the refinement only slides along), while
  // the request is not met and the best is not a minimum by the Newton.
  std::sort(polish_from.begin(), polish_from.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  if (minimum && !options.polish_stationary) polish = 0;
  for (size_t i = 0; local && out.found && !out.met && i < polish_from.size() && i < size_t(polish) &&
                     !out_of_time();
       ++i) {
    Eigen::VectorXd y = polish_from[i].second;
    const SolveReport rep = local->solve(problem, objective, &y);
    out.polished = true;
    if (i == 0 || rep.converged()) out.local = rep;
    double f;
    if (!rep.converged() || !objective.evaluate(problem, y, &f, nullptr)) continue;
    if (out.polished_best ? !(f < out.value) : !(f <= out.value * (1 + 1e-9) + 1e-15)) continue;
    const EquilibriumAnalysis a = analyze_inverse_point(problem, y);
    if (!a.stable) continue;
    out.found = false;  // replaces the best even at an equal value: a converged optimum
    consider(y, f, a, false);
    out.polished_best = true;
  }
}

// The sampling the search ranks: of this model, or (sampling_segments) of
// the same strips in fewer segments. The tip wrenches chart the equilibria
// of both alike, so a coarse sample's z is lifted onto this model's rails
// by a projection (search_samples); the sampling then costs the same at
// every n. `known` points go with their wrenches.
std::shared_ptr<const RedundancySampling> sampling_for(const InverseEquilibrium& problem,
                                                       const InverseObjective& objective,
                                                       const RedundancySamplingOptions& sampling,
                                                       const GlobalSearchOptions& options,
                                                       const std::vector<Eigen::VectorXd>& known, bool* coarse) {
  std::shared_ptr<const Manipulator> m = problem.manipulator();
  const int segments = m->model.discretization.segments;
  // Only an objective of the compliance ranks without the sample's y.
  *coarse = objective.uses_stiffness() && options.sampling_segments > 0 && segments > options.sampling_segments;
  std::vector<Eigen::VectorXd> seeds = known;
  if (*coarse) {
    const WrenchChart fine(m, problem.pose(), problem.load());
    m = coarse_manipulator(*m, options.sampling_segments);
    const WrenchChart chart(m, problem.pose(), problem.load());
    ChartPoint point = chart.make_point();
    seeds.clear();
    for (const Eigen::VectorXd& y : known) {
      const ChartWrenches z = fine.wrenches_of(y);
      if (chart.shoot(z, false, &point)) seeds.push_back(chart.inverse_unknowns(z, point));
    }
  }
  if (options.use_cache) return cached_redundancy(m, problem.pose(), problem.load(), sampling, seeds, options.deadline);
  return std::make_shared<const RedundancySampling>(
      sample_redundancy(m, problem.pose(), problem.load(), sampling, seeds, options.deadline));
}

}  // namespace

GlobalSearchResult search_globally(const InverseEquilibrium& problem, const InverseObjective& objective,
                                   InverseBackend* local, const GlobalSearchOptions& options,
                                   const std::vector<Eigen::VectorXd>& known) {
  if (std::string why; !options.validate(&why)) throw std::invalid_argument(why);
  const auto t0 = Clock::now();
  GlobalSearchResult out;
  // A request that a point can meet (a target) is first looked for in the
  // quick sampling; what is met there stands (stable and exact, as below).
  if (objective.states_request() && options.quick_nodes > 0 && options.quick_nodes < options.sampling.max_nodes) {
    RedundancySamplingOptions quick = options.sampling;
    quick.max_nodes = options.quick_nodes;
    out.sampling = sampling_for(problem, objective, quick, options, known, &out.coarse_sampling);
    // A walk that ended before its cap covered the whole set: the whole
    // search is this one (with the polish). Not so a sampling moved from a
    // nearby pose (no walk: its moves are its seeds).
    const bool whole_set =
        out.sampling->complete && !out.sampling->reused && out.sampling->node_solves < quick.max_nodes;
    search_samples(problem, objective, local, options, whole_set ? options.polish : 0, out);
    if (out.met || whole_set || options.deadline.passed()) {
      out.quick = !whole_set && out.met;
      if (!out.sampling->complete || (out.polished && out.local.status == SolveStatus::kTimeLimit) ||
          (!out.met && !whole_set))  // the deadline kept the whole search from starting
        out.time_limit_reached = true;
      out.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
      return out;
    }
  }
  GlobalSearchResult whole;
  whole.sampling = sampling_for(problem, objective, options.sampling, options, known, &whole.coarse_sampling);
  search_samples(problem, objective, local, options, options.polish, whole);
  // The quick stage's best, where the whole search did not improve on it.
  if (out.found && (!whole.found || out.value < whole.value)) {
    whole.found = true;
    whole.y = out.y;
    whole.value = out.value;
    whole.analysis = out.analysis;
    whole.stationary = out.stationary;
    whole.met = out.met;
    whole.polished_best = false;
  }
  whole.refined += out.refined;
  whole.time_limit_reached |= out.time_limit_reached;
  out = std::move(whole);
  if (!out.sampling->complete || (out.polished && out.local.status == SolveStatus::kTimeLimit))
    out.time_limit_reached = true;
  out.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace ppcm
