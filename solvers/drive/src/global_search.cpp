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
using drive_detail::refine_in_chart;
using drive_detail::value_at;

}  // namespace

bool GlobalSearchOptions::validate(std::string* why) const {
  if (!sampling.validate(why)) return false;
  std::ostringstream os;
  if (candidates < 1) os << "candidates must be >= 1, got " << candidates;
  else if (refine_iterations < 0) os << "refine_iterations must be >= 0, got " << refine_iterations;
  else if (polish < 0) os << "polish must be >= 0, got " << polish;
  else if (quick_nodes < 0) os << "quick_nodes must be >= 0, got " << quick_nodes;
  else if (sampling_segments < 0) os << "sampling_segments must be >= 0, got " << sampling_segments;
  else if (!(distinct >= 0)) os << "distinct must be >= 0, got " << distinct;
  else return true;
  *why = os.str();
  return false;
}

namespace {

// Steps 2-4 on one sampling (already in out.sampling); `polish`: how many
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

  // 3. Refine the best distinct stable candidates in the chart.
  const bool least_squares = (objective.forms() & kLeastSquares) != 0;
  std::vector<std::pair<double, Eigen::VectorXd>> polish_from;  // refined stable points by value
  std::vector<Inputs> chosen;
  for (const Ranked& r : ranked) {
    if (out.met || int(chosen.size()) >= options.candidates || out_of_time()) break;
    const RedundancySample* sample = &out.sampling->samples[r.index];
    bool near = false;
    for (const Inputs& c : chosen)
      near |= scaled_inputs(c - sample->y.head<6>(), length).lpNorm<Eigen::Infinity>() < options.distinct;
    if (near) continue;
    RedundancySample lifted;
    if (out.coarse_sampling) {  // the coarse sample's wrenches, onto this model's rails
      lifted.z = sample->z;
      if (!walker.project(&lifted.z, 30)) continue;
      lifted.y = chart.inverse_unknowns(lifted.z, walker.point());
      // The projection may move the inputs (past a limit, or to another
      // sheet): the tests on them again.
      if (!inputs_within_limits(manipulator->model, lifted.y.head<6>())) continue;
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

  // 4. The local backend's own optimum from the best refined points (it
  // has the input bounds, which the refinement only slides along), while
  // the request is not met.
  std::sort(polish_from.begin(), polish_from.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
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
    Model model = m->model;
    model.discretization.segments = options.sampling_segments;
    const WrenchChart fine(m, problem.pose(), problem.load());
    m = make_manipulator(model);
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
