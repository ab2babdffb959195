#include "ppcm/solvers/stiffness_range.hpp"

#include <chrono>
#include <sstream>
#include <stdexcept>

#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {

double stiffness_along(const Eigen::Matrix3d& compliance, const Eigen::Vector3d& d) {
  return 1.0 / d.dot(compliance * d);
}

namespace {
using Clock = std::chrono::steady_clock;

}  // namespace

StiffnessRangeResult stiffness_range(const Model& model, const Pose& pose, const Wrench& load,
                                     const std::vector<Eigen::Vector3d>& directions,
                                     const StiffnessRangeOptions& options) {
  const auto t0 = Clock::now();
  for (const Eigen::Vector3d& d : directions)
    if (!d.allFinite() || d.norm() == 0) {
      std::ostringstream os;
      os << "a direction must be finite and not zero (got " << d.transpose() << ")";
      throw std::invalid_argument(os.str());
    }
  StiffnessRangeResult out;
  out.report.solver = "global search";
  if (std::string why; !pose.allFinite() || !pose_within_reach(model, pose, &why)) {
    out.report.status = SolveStatus::kInfeasible;
    out.report.message = pose.allFinite() ? why : "the pose is not finite";
    for (const Eigen::Vector3d& d : directions) out.directions.push_back({d.normalized(), false, {}, {}});
    out.report.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return out;
  }
  const auto manipulator = make_manipulator(model);
  const InverseEquilibrium problem(manipulator, pose, load);
  const double length = manipulator->characteristic_length;
  const auto newton = make_forward_backend("newton");
  // The greatest is polished by ipopt from the chart's refinement (its own
  // stationarity test; the refinement converges only linearly there).
  InverseBackendOptions polish_options;
  polish_options.deadline = options.deadline;
  // Without Ipopt no polish (null): newton cannot take max-stiffness.
  const auto polish = has_inverse_backend("ipopt") ? make_inverse_backend("ipopt", polish_options) : nullptr;
  GlobalSearchOptions search = options.search;
  search.deadline = options.deadline;
  search.sampling_segments = 0;  // the least stiffness and --samples are the samples themselves, of this model
  bool out_of_time = false;
  const ForwardLayout FL{model.passive_joints_per_limb()};

  int failures = 0;
  std::ostringstream why;
  for (const Eigen::Vector3d& d_raw : directions) {
    DirectionRange range;
    range.direction = d_raw.normalized();
    const Eigen::Vector3d& d = range.direction;
    if (options.deadline.passed()) {
      out_of_time = true;
      out.directions.push_back(range);
      continue;
    }
    // The greatest: max-stiffness along d. Its objective measures rotation
    // as an arc l phi; (dx, dy, dphi / l^2) makes its direction d itself.
    const auto objective =
        make_max_stiffness_objective(Eigen::Vector3d(d(0), d(1), d(2) / (length * length)), length);
    const GlobalSearchResult g = search_globally(problem, *objective, polish.get(), search);
    out_of_time |= g.time_limit_reached;
    out.sampling = g.sampling;
    // The least: the stable sample of least stiffness along d.
    std::vector<std::pair<double, int>> order;
    for (int i = 0; i < int(g.sampling->samples.size()); ++i)
      if (g.sampling->samples[i].stiffness)
        order.push_back({stiffness_along(g.sampling->samples[i].compliance, d), i});
    std::sort(order.begin(), order.end());
    std::optional<Eigen::VectorXd> least_y;
    for (const auto& [k, i] : order)
      if (analyze_inverse_point(problem, g.sampling->samples[i].y).stable) {
        least_y = g.sampling->samples[i].y;
        break;
      }
    const auto extreme = [&](const Eigen::VectorXd& y, StiffnessExtreme* e) {
      e->inputs = y.head<6>();
      e->equilibrium = round_trip(problem, y, *newton, /*require_stable=*/true);
      const ForwardResult& r = e->equilibrium;
      if (!r.report.converged() || !r.analysis.stiffness) return false;
      if (!((r.state.segment<3>(FL.pose()) - pose).lpNorm<Eigen::Infinity>() <= options.pose_tolerance)) return false;
      e->stiffness = stiffness_along(r.analysis.compliance, d);
      return true;
    };
    range.found = g.found && least_y && extreme(g.y, &range.greatest) && extreme(*least_y, &range.least);
    if (!range.found) {
      ++failures;
      why << (failures > 1 ? "; " : "") << "direction " << d.transpose() << ": "
          << (g.time_limit_reached ? "the time limit ran out" : !g.found ? "no stable equilibrium sampled"
                                                                          : "a round trip failed");
    }
    out.directions.push_back(range);
  }
  if (out.sampling)
    for (const RedundancySample& s : out.sampling->samples) out.positive_samples += s.stiffness.has_value();
  out.report.status = out_of_time     ? SolveStatus::kTimeLimit
                      : failures == 0 ? SolveStatus::kConverged
                                      : SolveStatus::kInfeasible;
  std::ostringstream msg;
  if (out_of_time) {
    int done = 0;
    for (const DirectionRange& r : out.directions) done += r.found;
    msg << "the time limit ran out: " << done << " of " << out.directions.size() << " directions done"
        << (failures ? " (" + why.str() + ")" : "");
  }
  else if (failures == 0)
    msg << "over " << (out.sampling ? out.sampling->samples.size() : 0) << " sampled equilibria at the pose";
  else
    msg << why.str();
  out.report.message = msg.str();
  out.report.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace ppcm
