#include "ppcm/solvers/inverse_solve.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/solvers/multistart.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {

namespace {

// Seeds of the search for a stable optimum when the first one is unstable
// (each a Gauss-Newton walk, ~3 ms at n = 20; the local runs are fewer, as
// seeds that lie together are polished once).
constexpr int kStableSearchSamples = 40;

using Clock = std::chrono::steady_clock;

// Tracks the pose from `from` to `to` with Gauss-Newton `nearest`, each step
// staying nearest to the previous inputs. y holds the equilibrium at `from`.
SolveReport track_pose(const std::shared_ptr<const Manipulator>& manipulator, const Pose& from, const Pose& to,
                       const Wrench& load, InverseBackend& newton, Eigen::VectorXd* y, int* steps) {
  const double length = manipulator->characteristic_length;
  double s = 0.0, h = 1.0;
  SolveReport rep;
  rep.status = SolveStatus::kConverged;
  rep.message = "already at the pose";
  while (s < 1.0) {
    const double st = s + h > 1.0 - 1e-9 ? 1.0 : s + h;
    InverseEquilibrium problem(manipulator, from + st * (to - from), load);
    NearestObjective stay(y->head<6>(), length);
    Eigen::VectorXd yt = *y;
    rep = newton.solve(problem, stay, &yt);
    ++*steps;
    if (rep.status == SolveStatus::kTimeLimit) return rep;
    if (rep.converged()) {
      *y = yt;
      s = st;
      h = std::min(1.0, 2.0 * h);
    } else {
      h *= 0.5;
      if (h < 1.0 / 1024) {
        std::ostringstream os;
        os << "the pose could not be reached from the start: tracking stalled " << s
           << " of the way (last solve: " << rep.message << ")";
        rep.message = os.str();
        return rep;
      }
    }
    if (*steps > 400) {
      rep.status = SolveStatus::kIterationLimit;
      rep.message = "pose tracking took more than 400 steps";
      return rep;
    }
  }
  return rep;
}

bool within_limits(const Model& m, const Inputs& u, std::string* why) {
  try {
    check_inputs(m, u);
    return true;
  } catch (const InputError& e) {
    *why = e.what();
    return false;
  }
}

}  // namespace

ForwardResult round_trip(const InverseEquilibrium& problem, const Eigen::VectorXd& y, ForwardBackend& backend,
                         bool require_stable) {
  const ForwardEquilibrium forward = problem.forward_at(y.head<6>());
  Eigen::VectorXd x = problem.forward_state_of(y);
  return equilibrium_result(forward, x, backend.solve(forward, &x), require_stable);
}

InverseResult solve_inverse(const Model& model, const Pose& pose, const Wrench& load,
                            const InverseObjective& objective, const InverseSolveOptions& opt) {
  const auto t0 = Clock::now();
  // Ipopt by default where it is built: the most robust here (loaded poses,
  // every objective).
  // `newton` is the fast one for tracking a path with `nearest`.
  const std::string solver = !opt.solver.empty() ? opt.solver : default_inverse_backend();
  InverseBackendOptions backend_options = opt.backend;
  if (!opt.deadline.none()) backend_options.deadline = opt.deadline;
  auto backend = make_inverse_backend(solver, backend_options);
  if (!backend->supports(objective))
    throw std::invalid_argument("solver '" + solver + "' does not support the objective '" + objective.name() + "'");

  InverseResult out;
  out.report.solver = solver;
  auto finish = [&](SolveStatus s, const std::string& msg) {
    out.report.status = s;
    out.report.message = msg;
    out.report.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return out;
  };

  // 0. A pose no strip can reach is refused before any set-up: each clamp
  // point must lie within a strip length of some base position on its rail.
  if (!pose.allFinite()) return finish(SolveStatus::kInfeasible, "the pose is not finite");
  if (std::string why; !pose_within_reach(model, pose, &why)) return finish(SolveStatus::kInfeasible, why);

  // 1-2. A feasible point at the asked pose: track the pose from the
  // equilibrium at the start inputs. The straight start is singular
  // (docs/model.md §14) and symmetric: when tracking cannot leave it, retry from
  // start inputs nudged off the symmetry (2 mm, 0.02 rad), then restore the
  // equilibrium directly from beam-theory strip shapes at the asked pose.
  const Inputs u_start = opt.start_inputs ? *opt.start_inputs : straight_configuration(model).inputs;
  const Inputs nudge = (Inputs() << 0.0, 0.02, 0.002, 0.02, 0.0, 0.02).finished();
  const std::shared_ptr<const Manipulator> manipulator = make_manipulator(model);
  InverseEquilibrium problem(manipulator, pose, load);
  // The Gauss-Newton `newton` backends that find a feasible start, made once.
  InverseBackendOptions feasible_only = backend_options;
  feasible_only.stop_when_feasible = true;
  const std::unique_ptr<InverseBackend> restore = make_inverse_backend("newton", feasible_only);
  const std::unique_ptr<ForwardBackend> forward_newton = make_forward_backend("newton");
  const ForwardLayout FL{model.passive_joints_per_limb()};
  Eigen::VectorXd y;
  SolveReport rep;
  // The round trip at y, analysed (its stability decides on the search
  // below, so it is not required here).
  const auto round_trip_y = [&] { return round_trip(problem, y, *forward_newton, /*require_stable=*/false); };

  // Globally: the best stable point of the sampled redundancy, polished.
  const bool global = opt.search == InverseSearch::kGlobal ||
                      (opt.search == InverseSearch::kAuto && objective.uses_stiffness());
  if (global) {
    GlobalSearchOptions global_options = opt.global;
    global_options.deadline = opt.deadline;
    out.global = search_globally(problem, objective, backend.get(), global_options);
    const GlobalSearchResult& g = *out.global;
    if (g.found && g.time_limit_reached && !g.met) {
      out.has_point = true;
      out.y = g.y;
      out.inputs = g.y.head<6>();
      out.objective_value = g.value;
      std::ostringstream os;
      os << "the time limit ran out during the global search; the best stable point of "
         << g.sampling->samples.size() << " sampled equilibria (" << g.refined << " refined) is returned";
      return finish(SolveStatus::kTimeLimit, os.str());
    }
    if (g.found) {
      y = g.y;
      std::ostringstream os;
      os << "global search over " << g.sampling->samples.size() << " sampled equilibria, " << g.refined
         << " refined in the chart";
      if (g.met) {
        rep.status = SolveStatus::kConverged;
        os << "; the request is met";
      } else if (g.polished_best) {
        rep = g.local;
        os << "; polished by " << solver << ": " << g.local.message;
      } else if (objective.states_request()) {
        // The request cannot be met: the best stable point found is the
        // nearest attainable answer (the checks below say by how much).
        rep.status = SolveStatus::kConverged;
        os << "; the nearest attainable point found"
           << (g.polished_best ? " (polished by " + solver + ")"
                               : g.stationary ? " (a stationary point of the refinement)" : "");
      } else if (g.stationary) {
        // A stationary point of the refinement on the solution set is an
        // optimum (of the least-squares form) in its own right.
        rep.status = SolveStatus::kConverged;
        if (g.polished)
          os << "; a stationary point of the refinement (" << solver << " did not converge from it: "
             << g.local.message << ")";
        else
          os << "; a minimum on the solution set by the chart's Newton (not polished by " << solver
             << ", which would only confirm it)";
      } else {
        rep.status = SolveStatus::kNoProgress;
        os << "; " << solver << " did not converge from the best point"
           << (g.polished ? " (" + g.local.message + ")" : "");
      }
      rep.message = os.str();
      out.equilibrium = round_trip_y();
    } else if (g.time_limit_reached) {
      return finish(SolveStatus::kTimeLimit, "the time limit ran out during the global search, before a stable point was found");
    } else if (opt.search == InverseSearch::kGlobal) {
      out.has_point = false;
      return finish(SolveStatus::kInfeasible, "the global search found no stable equilibrium within the limits at this pose (" +
                                                  std::to_string(g.sampling->samples.size()) + " sampled)");
    }
  }
  const bool local = !global || !out.global->found;

  std::string why_not = "no stable equilibrium at the start inputs";
  bool feasible = !local;
  for (const Inputs& u0 : {Inputs(u_start), Inputs(u_start + nudge), Inputs(u_start - nudge)}) {
    if (feasible) break;
    if (opt.deadline.passed()) return finish(SolveStatus::kTimeLimit, "the time limit ran out before a feasible point at the pose was found");
    ForwardSolveOptions forward_options;
    forward_options.deadline = opt.deadline;
    const ForwardResult start = solve_forward(manipulator, u0, load, forward_options);
    if (!start.report.converged()) {
      why_not = "no stable equilibrium at the start inputs: " + start.report.message;
      continue;
    }
    y = problem.pack(u0, start.state);
    const SolveReport tracked =
        track_pose(manipulator, start.state.segment<3>(FL.pose()), pose, load, *restore, &y, &out.tracking_steps);
    feasible = tracked.converged();
    if (!feasible) why_not = tracked.message;
  }
  if (!feasible) {
    // The equilibrium restored directly at the asked pose, from beam-theory
    // shapes bowed each way: a lowered pose compresses the strips, which
    // must buckle to one side (the straight shapes are singular,
    // docs/model.md §14). A stable point first.
    const NearestObjective stay(u_start, manipulator->characteristic_length);
    const ForwardEquilibrium at_start = problem.forward_at(u_start);
    std::optional<Eigen::VectorXd> unstable_point;
    for (const auto& bow : kBowPatterns) {
      if (opt.deadline.passed()) break;
      Eigen::VectorXd x = guess_state(at_start, pose);
      add_bow(at_start, bow, &x, 0.5);
      Eigen::VectorXd yt = problem.pack(u_start, x);
      if (!restore->solve(problem, stay, &yt).converged()) continue;
      if (analyze_inverse_point(problem, yt).stable) {
        y = yt;
        feasible = true;
        break;
      }
      if (!unstable_point) unstable_point = yt;
    }
    if (!feasible && unstable_point) {
      y = *unstable_point;
      feasible = true;
    }
  }
  if (!feasible) {
    out.has_point = false;
    if (opt.deadline.passed())
      return finish(SolveStatus::kTimeLimit, "the time limit ran out before a feasible point at the pose was found");
    return finish(SolveStatus::kInfeasible, why_not);
  }

  // 3. The objective; where its optimum is unstable, a multistart over the
  // same backend that ranks stable optima first (seeded by Gauss-Newton walks
  // across the redundancy: another working mode of the strips).
  const Eigen::VectorXd y_feasible = y;
  if (local) rep = backend->solve(problem, objective, &y);
  if (local && rep.converged()) out.equilibrium = round_trip_y();
  if (local && out.equilibrium.has_equilibrium() && !out.equilibrium.analysis.stable && !opt.deadline.passed()) {
    MultistartOptions search;
    search.samples = kStableSearchSamples;
    InverseBackendOptions walk = backend_options;
    walk.stop_when_feasible = false;
    walk.max_iterations = search.walk_iterations;
    auto multistart = make_multistart_backend(solver, make_inverse_backend(solver, backend_options),
                                              make_inverse_backend("newton", walk), backend_options, search);
    Eigen::VectorXd y_stable = y_feasible;
    const SolveReport stable = multistart->solve(problem, objective, &y_stable);
    if (stable.converged()) {
      y = y_stable;
      rep = stable;
      rep.message = "the first optimum was unstable; a search over " + std::to_string(search.samples) +
                    " seeds found a stable one: " + stable.message;
      out.equilibrium = round_trip_y();
    }
  }
  out.report.iterations = rep.iterations;
  out.report.history = rep.history;
  out.report.residual_inf = rep.residual_inf;
  out.has_point = y.allFinite();
  out.y = y;
  out.inputs = y.head<6>();
  double value = 0.0;
  const bool evaluated = out.has_point && objective.evaluate(problem, y, &value, nullptr);
  if (evaluated) out.objective_value = value;
  if (!rep.converged())
    return finish(rep.status, solver + ": " + rep.message +
                                  (out.has_point && !evaluated ? "; no objective value at the point returned" : ""));

  // 4. Checks: limits, round trip, stability, and the request itself.
  std::string why;
  if (!within_limits(model, out.inputs, &why)) return finish(SolveStatus::kInfeasible, "the optimum violates the limits: " + why);
  if (!out.equilibrium.report.converged())
    return finish(SolveStatus::kNumericalFailure, "the round trip failed: " + out.equilibrium.report.message);
  out.pose_error = out.equilibrium.state.segment<3>(FL.pose()) - pose;
  if (!(out.pose_error.lpNorm<Eigen::Infinity>() <= opt.pose_tolerance)) {
    std::ostringstream os;
    os << "the round trip reaches the pose only to " << out.pose_error.lpNorm<Eigen::Infinity>();
    return finish(SolveStatus::kNumericalFailure, os.str());
  }
  if (!out.equilibrium.analysis.stable) {
    std::ostringstream os;
    os << "the equilibrium at the inputs found is unstable (margin " << out.equilibrium.analysis.stability_margin << ")";
    return finish(SolveStatus::kUnstable, os.str());
  }
  if (!out.objective_value)
    return finish(SolveStatus::kNumericalFailure, "the objective cannot be evaluated at the stable equilibrium found");
  if (std::string why; !objective.met(*out.objective_value, &why)) return finish(SolveStatus::kInfeasible, why);
  std::ostringstream os;
  os << solver << ": " << rep.message << "; round trip to " << out.pose_error.lpNorm<Eigen::Infinity>();
  return finish(SolveStatus::kConverged, os.str());
}

}  // namespace ppcm
