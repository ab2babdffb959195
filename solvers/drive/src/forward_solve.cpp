#include "ppcm/solvers/forward_solve.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>

#include "continuation.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

bool ForwardSolveOptions::validate(std::string* why) const {
  std::ostringstream os;
  if (!(initial_step > 0 && initial_step <= 1)) os << "initial_step must be in (0, 1] (got " << initial_step << ")";
  else if (!(min_step > 0 && min_step <= initial_step)) os << "min_step must be in (0, initial_step] (got " << min_step << ")";
  else if (!(max_step >= initial_step && max_step <= 1)) os << "max_step must be in [initial_step, 1] (got " << max_step << ")";
  else if (max_steps < 1) os << "max_steps must be >= 1 (got " << max_steps << ")";
  else if (guess_pose && !guess_pose->allFinite()) os << "the guessed pose is not finite";
  else if (guess_pose && guess_state) os << "give a guessed pose or a guessed state, not both";
  else if (guess_state && !guess_state->allFinite()) os << "the guessed state is not finite";
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

namespace {

using Clock = std::chrono::steady_clock;

// A start for a guessed pose: beam-theory shapes bowed by `bow`, then each
// strip solved with its tip clamped at the guessed platform (the platform
// held there), so that the strips' shapes, not only the pose, are those of
// an equilibrium near the guess: a compressed clamped strip has two buckled
// shapes, and the bow picks one. Falls back to the bowed beam-theory shapes
// where the clamped strips have no equilibrium (a clamp out of reach).
Eigen::VectorXd clamped_start(const ForwardEquilibrium& problem, const Pose& pose, const std::array<int, 3>& bow,
                              ForwardBackend& newton) {
  ForwardEquilibrium held = problem;
  held.set_held_pose(pose);
  Eigen::VectorXd x = guess_state(problem, pose);
  add_bow(problem, bow, &x, 0.5);
  const Eigen::VectorXd beam = x;
  if (newton.solve(held, &x).converged()) return x;
  return beam;
}

}  // namespace

ForwardResult equilibrium_result(const ForwardEquilibrium& problem, const Eigen::VectorXd& x, SolveReport report,
                                 bool require_stable, const EquilibriumAnalysis* analysis) {
  ForwardResult r;
  r.inputs = problem.inputs();
  r.load = problem.load();
  r.state = x;
  r.report = std::move(report);
  if (!r.report.converged()) return r;
  r.analysis = analysis ? *analysis : analyze_forward_state(problem, x);
  r.shape = describe_equilibrium(problem, x);
  if (require_stable && !r.analysis.stable) {
    r.report.status = SolveStatus::kUnstable;
    std::ostringstream os;
    os << "the equilibrium found is unstable (stability margin " << r.analysis.stability_margin << ")";
    r.report.message = os.str();
  }
  return r;
}

ForwardResult solve_forward(const Model& model, const Inputs& inputs, const Wrench& load,
                            const ForwardSolveOptions& opt) {
  return solve_forward(make_manipulator(model), inputs, load, opt);
}

ForwardResult solve_forward(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs, const Wrench& load,
                            const ForwardSolveOptions& opt) {
  const auto t0 = Clock::now();
  std::string why;
  if (!opt.validate(&why)) throw std::invalid_argument(why);
  // Two of the chosen backend: one that follows a continuation's branch
  // whatever its stability, one that asks for a stable end (the Newton
  // backends then descend the energy from stalls and saddles).
  ForwardBackendOptions backend_options = opt.backend ? *opt.backend : forward_backend(opt.solver).defaults;
  backend_options.seek_stable = false;
  if (!opt.deadline.none()) backend_options.deadline = opt.deadline;
  std::unique_ptr<ForwardBackend> backend = make_forward_backend(opt.solver, backend_options);
  backend_options.seek_stable = opt.require_stable;
  std::unique_ptr<ForwardBackend> seeking = make_forward_backend(opt.solver, backend_options);
  const Model& model = manipulator->model;
  ForwardEquilibrium problem(std::move(manipulator), inputs, load);
  ForwardResult result;
  result.inputs = inputs;
  result.load = load;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  // Inputs no configuration can reach are refused before any set-up.
  if (std::string out_of_reach; !inputs_within_reach(model, inputs, &out_of_reach)) {
    result.report.status = SolveStatus::kInfeasible;
    result.report.solver = backend->name();
    result.report.message = out_of_reach;
    result.report.time_s = elapsed();
    return result;
  }
  auto accept = [&](ForwardResult& r) {
    const int steps = r.continuation_steps;
    r = equilibrium_result(problem, r.state, r.report, opt.require_stable);
    r.continuation_steps = steps;
  };

  if (opt.guess_pose || opt.guess_state) {
    if (opt.guess_state && opt.guess_state->size() != problem.layout().size()) {
      std::ostringstream os;
      os << "the guessed state has " << opt.guess_state->size() << " unknowns, this model's forward problem "
         << problem.layout().size() << " (another number of segments or axial joints?)";
      throw std::invalid_argument(os.str());
    }
    if (opt.guess_state) {
      result.state = *opt.guess_state;
      result.report = seeking->solve(problem, &result.state);
      accept(result);
      result.report.time_s = elapsed();
      return result;
    }
    // Every bow of the clamped strips, released: the equilibrium nearest to
    // the guessed pose wins, a stable one before an unstable one.
    const std::unique_ptr<ForwardBackend> newton = make_forward_backend("newton");
    // Distinct equilibria lie mm apart; mirror images about a guess on the
    // symmetry line are equally near to round-off amplified by Newton's
    // conditioning near the bifurcation: both far from 1e-9 L.
    const double kTie = 1e-9 * problem.manipulator()->characteristic_length;
    std::optional<ForwardResult> best;
    double best_distance = HUGE_VAL;
    bool best_converged = false;
    int iterations = 0, bows_tried = 0;
    for (const auto& bow : kBowPatterns) {
      if (best && opt.deadline.passed()) break;
      ++bows_tried;
      ForwardResult r;
      r.state = clamped_start(problem, *opt.guess_pose, bow, *newton);
      r.report = seeking->solve(problem, &r.state);
      iterations += r.report.iterations;
      accept(r);
      if (!r.has_equilibrium()) {
        if (!best) best = r;
        continue;
      }
      // A converged (stable, where asked) one first; then the nearer, by
      // more than a tie: at a guess on a symmetry line two mirror images
      // are equally near, and the earlier bow in kBowPatterns' order is
      // kept, not whichever round-off favoured (the branch `path` took
      // from home flipped with n).
      const double distance = (r.shape->pose - *opt.guess_pose).norm();  // [m, rad]
      const bool converged = r.report.converged();
      if ((converged && !best_converged) ||
          (converged == best_converged && distance < best_distance - kTie)) {
        best_distance = distance;
        best_converged = converged;
        best = r;
      }
    }
    result = *best;
    result.report.iterations = iterations;
    const int bows = static_cast<int>(kBowPatterns.size());
    if (bows_tried < bows && result.has_equilibrium()) {
      // Still an equilibrium, but maybe not the nearest: say so.
      result.report.message += "; the time limit ended the search after " + std::to_string(bows_tried) + " of " +
                               std::to_string(bows) + " bows of the clamped strips: the nearest of those";
    }
    result.report.time_s = elapsed();
    return result;
  }

  StraightConfiguration start;
  try {
    start = straight_configuration(model);
  } catch (const std::exception& e) {
    result.report.status = SolveStatus::kInfeasible;
    result.report.solver = backend->name();
    result.report.message = e.what();
    return result;
  }
  // Paths tried in turn: straight to the inputs, then revolute inputs first,
  // then prismatic first (a stall at a fold on one path may be avoided on
  // another). On each, bow patterns until the equilibrium reached is stable.
  const std::vector<std::vector<Inputs>> paths = drive_detail::continuation_paths(start, inputs);
  const drive_detail::ContinuationSteps steps{opt.initial_step, opt.max_step, opt.min_step, opt.max_steps};
  std::optional<ForwardResult> unstable, stalled;
  bool found = false;
  int total_steps = 0, total_iterations = 0;
  for (const auto& waypoints : paths) {
    for (const auto& bow : kBowPatterns) {
      if (opt.deadline.passed() && (unstable || stalled)) break;
      drive_detail::PathOutcome path = drive_detail::continue_from_straight(*backend, problem, start, waypoints, bow, steps);
      total_steps += path.steps;
      total_iterations += path.report.iterations;
      ForwardResult r;
      r.inputs = inputs;
      r.load = load;
      r.report = path.report;
      r.state = path.state;
      if (!r.report.converged()) {
        if (!stalled) stalled = r;
        if (path.polish_failed) continue;  // the path was followed: the next bow may polish
        break;  // a path that stalls stalls for every bow: the bow is tiny
      }
      accept(r);
      if (r.report.converged()) {
        result = r;
        found = true;
        break;
      }
      if (!unstable) unstable = r;
    }
    if (found || opt.deadline.passed()) break;
  }
  if (!found && opt.require_stable && !opt.deadline.passed()) {
    // Every path stalled (at a fold: the platform would snap there) or ended
    // at an unstable equilibrium: ask for a stable one at the inputs, from
    // where the paths got to; the Newton backends then descend the energy.
    for (const std::optional<ForwardResult>& from : {unstable, stalled}) {
      if (!from || from->state.size() != problem.layout().size()) continue;
      ForwardResult r = *from;
      r.report = seeking->solve(problem, &r.state);
      total_iterations += r.report.iterations;
      accept(r);
      if (r.report.converged()) {
        result = r;
        found = true;
        break;
      }
    }
  }
  if (!found) result = unstable ? *unstable : *stalled;
  if (!found && opt.deadline.passed()) {
    // Whatever the paths reached: the time limit is why there is no answer.
    result.shape.reset();
    result.report.status = SolveStatus::kTimeLimit;
    result.report.message = "the time limit ran out before a stable equilibrium was found (" + result.report.message + ")";
  }
  result.continuation_steps = total_steps;
  result.report.iterations = total_iterations;
  result.report.solver = backend->name();
  result.report.time_s = elapsed();
  return result;
}

}  // namespace ppcm
