#include "ppcm/solvers/inverse_tracking.hpp"

#include <chrono>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "chart_refinement.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/wrench_chart.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {

namespace {
using Clock = std::chrono::steady_clock;

TrackedPose from_cold(const InverseResult& r) {
  TrackedPose t;
  t.report = r.report;
  t.inputs = r.inputs;
  t.objective_value = r.objective_value.value_or(std::numeric_limits<double>::quiet_NaN());
  t.pose_error = r.pose_error;
  if (r.has_point && r.equilibrium.report.converged()) t.y = r.y;  // a start for the next pose
  return t;
}
}  // namespace

struct InverseTracker::Workspace {
  Model model;
  Wrench load;
  InverseTrackingOptions options;
  std::shared_ptr<const Manipulator> manipulator;
  std::unique_ptr<ForwardBackend> newton;
  std::string solver;
  std::unique_ptr<InverseBackend> polish;
  std::optional<TrackedPose> previous;
};

InverseTracker::InverseTracker(const Model& model, const Wrench& load, const InverseTrackingOptions& options)
    : w_(std::make_unique<Workspace>()) {
  w_->model = model;
  w_->load = load;
  w_->options = options;
  w_->manipulator = make_manipulator(model);
  w_->newton = make_forward_backend("newton");
  w_->solver = options.cold.solver.empty() ? default_inverse_backend() : options.cold.solver;
  w_->polish = make_inverse_backend(w_->solver, options.cold.backend);
}

InverseTracker::~InverseTracker() = default;

TrackedPose InverseTracker::step(const Pose& pose, const InverseObjective& objective) {
  if (!(objective.forms() & kLeastSquares))
    throw std::invalid_argument("tracking refines a least-squares form; the objective '" + objective.name() +
                                "' has none");
  const auto t0 = Clock::now();
  Workspace& w = *w_;
  const Model& model = w.model;
  const ForwardLayout FL{model.passive_joints_per_limb()};
  const bool have_previous = w.previous && w.previous->y.size() > 0;
  const auto finish = [&](TrackedPose t) {
    t.report.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    w.previous = t;
    return t;
  };
  if (have_previous) {
    const InverseEquilibrium problem(w.manipulator, pose, w.load);
    const WrenchChart chart(w.manipulator, pose, w.load);
    drive_detail::ChartWalker walker(chart);
    ChartWrenches z = chart.wrenches_of(w.previous->y);
    const double f_ls = drive_detail::refine_in_chart(problem, objective, walker, w.options.refine_iterations, &z);
    TrackedPose t;
    t.warm = true;
    t.y = chart.inverse_unknowns(z, walker.point());
    t.objective_value = f_ls;  // 1/2 |r|^2 is the objective for every least-squares form
    bool ok = std::isfinite(f_ls);
    if (ok && !(objective.states_request() && objective.met(f_ls, nullptr))) {
      Eigen::VectorXd y = t.y;
      const SolveReport p = w.polish->solve(problem, objective, &y);
      double f;
      if (p.converged() && objective.evaluate(problem, y, &f, nullptr) && f <= f_ls * (1 + 1e-9) + 1e-15) {
        t.y = y;
        t.objective_value = f;
        t.polished = true;
      }
    }
    t.inputs = t.y.head<6>();
    const ForwardResult e = round_trip(problem, t.y, *w.newton, /*require_stable=*/true);
    ok = ok && inputs_within_limits(model, t.inputs) && e.report.converged();
    if (ok) {
      t.pose_error = e.state.segment<3>(FL.pose()) - pose;
      ok = t.pose_error.lpNorm<Eigen::Infinity>() <= w.options.pose_tolerance;
    }
    // A request not met warm may be met elsewhere (the previous answer
    // was one of several inputs with its stiffness): the cold search.
    if (ok && objective.states_request() && !objective.met(t.objective_value, nullptr)) ok = false;
    if (ok) {
      t.report.status = SolveStatus::kConverged;
      t.report.solver = t.polished ? "chart refinement + " + w.solver : "chart refinement";
      t.report.message = "refined from the previous pose's answer";
      return finish(t);
    }
  }
  TrackedPose t = from_cold(solve_inverse(model, pose, w.load, objective, w.options.cold));
  if (have_previous) t.report.message = "the warm refinement failed; cold: " + t.report.message;
  return finish(t);
}

std::vector<TrackedPose> track_inverse(const Model& model, const std::vector<Pose>& poses, const Wrench& load,
                                       const std::vector<const InverseObjective*>& objectives,
                                       const InverseTrackingOptions& options) {
  if (objectives.size() != poses.size())
    throw std::invalid_argument("tracking needs one objective per pose (" + std::to_string(objectives.size()) +
                                " for " + std::to_string(poses.size()) + " poses)");
  InverseTracker tracker(model, load, options);
  std::vector<TrackedPose> out;
  for (size_t k = 0; k < poses.size(); ++k) {
    if (!objectives[k]) throw std::invalid_argument("tracking: no objective for pose " + std::to_string(k));
    out.push_back(tracker.step(poses[k], *objectives[k]));
  }
  return out;
}

std::vector<TrackedPose> track_inverse(const Model& model, const std::vector<Pose>& poses, const Wrench& load,
                                       const InverseObjective& objective, const InverseTrackingOptions& options) {
  return track_inverse(model, poses, load, std::vector<const InverseObjective*>(poses.size(), &objective), options);
}

}  // namespace ppcm
