#include "ppcm/solvers/forward_solve.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>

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
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

Eigen::VectorXd guess_state(const ForwardEquilibrium& problem, const Pose& pose) {
  // Each strip gets the linear curvature profile kappa(s) = a + b s of small-
  // deflection beam theory that turns it from its base tangent to its clamp
  // tangent and offsets it sideways onto the clamp point (an S-curve for a
  // pure offset). The chord shortening is left to the solver.
  const Model& m = problem.model();
  const ForwardLayout& L = problem.layout();
  Eigen::VectorXd x = problem.straight_state(pose);
  for (int j = 0; j < kNumLimbs; ++j) {
    const double len = m.strips[j].length;
    const double a0 = base_tangent_angle(m.rails[j], revolute_input(problem.inputs(), j));
    const se2::SE2 clamp = clamp_frame(m, j, pose);
    const double turn = std::remainder(clamp.angle - a0, 2 * M_PI);
    const se2::Vec2 base = m.rails[j].origin + prismatic_input(problem.inputs(), j) * m.rails[j].direction;
    const double offset = se2::cross(se2::unit(a0), clamp.t - base);  // to the left of the base tangent
    // a L + b L^2/2 = turn, a L^2/2 + b L^3/6 = offset
    Eigen::Matrix2d M;
    M << len, len * len / 2, len * len / 2, len * len * len / 6;
    const Eigen::Vector2d ab = M.inverse() * Eigen::Vector2d(turn, offset);
    const int n = m.discretization.segments;
    const double l = len / n;
    for (int i = 0; i < n; ++i)
      x(L.theta(j) + passive_revolute_index(m.discretization, i)) = l * (ab(0) + ab(1) * (i + 0.5) * l);
  }
  return x;
}

EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x) {
  EnergyEquilibrium energy(problem.model(), problem.inputs(), problem.load());
  return analyze_equilibrium(energy, energy_variables(problem, x), tip_multipliers(problem, x));
}

namespace {

using Clock = std::chrono::steady_clock;

// A small first-buckling-mode bow (curvature ~ cos(2 pi s / L), which leaves
// the tip pose almost unchanged) to leave the symmetric straight state on a
// chosen side of the bifurcation of MODEL.md §7.
void add_bow(const ForwardEquilibrium& problem, const std::array<int, 3>& signs, Eigen::VectorXd* x) {
  const Discretization& d = problem.model().discretization;
  const double eps = 0.02 / d.segments;
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < d.segments; ++i)
      (*x)(problem.layout().theta(j) + passive_revolute_index(d, i)) +=
          signs[j] * eps * std::cos(2 * M_PI * (i + 0.5) / d.segments);
}

struct PathOutcome {
  SolveReport report;
  Eigen::VectorXd state;
  int steps = 0;
};

// Continuation along the piecewise-linear input path start -> waypoints ->
// target, the load growing in proportion along the whole path.
PathOutcome continue_from_straight(ForwardBackend& backend, const ForwardEquilibrium& target,
                                   const StraightConfiguration& start, const std::vector<Inputs>& waypoints,
                                   const std::array<int, 3>& bow, const ForwardSolveOptions& opt) {
  std::vector<Inputs> corners{start.inputs};
  corners.insert(corners.end(), waypoints.begin(), waypoints.end());
  corners.push_back(target.inputs());
  const int legs = static_cast<int>(corners.size()) - 1;
  ForwardEquilibrium path(target.model(), start.inputs, Wrench::Zero());
  Eigen::VectorXd x = path.straight_state(start.pose);
  PathOutcome out;
  int iterations = 0;
  for (int leg = 0; leg < legs; ++leg) {
    Eigen::VectorXd x_prev;
    double lam = 0.0, lam_prev = 0.0, h = opt.initial_step;
    while (lam < 1.0) {
      if (out.steps >= opt.max_steps) {
        out.report.status = SolveStatus::kIterationLimit;
        std::ostringstream os;
        os << "continuation from the straight configuration used " << opt.max_steps << " steps and reached only "
           << (leg + lam) / legs << " of the way";
        out.report.message = os.str();
        return out;
      }
      const double lt = lam + h > 1.0 - 1e-9 ? 1.0 : lam + h;  // no sliver of a last step
      path.set_inputs(corners[leg] + lt * (corners[leg + 1] - corners[leg]));
      path.set_load((leg + lt) / legs * target.load());
      // Predictor: the secant through the last two solutions; for the very
      // first step, beam-theory strip shapes at the start pose (the straight
      // state is singular, MODEL.md §7, and a poor start for any bent target).
      Eigen::VectorXd xt = x;
      if (x_prev.size()) {
        xt += (lt - lam) / (lam - lam_prev) * (x - x_prev);
      } else if (leg == 0) {
        xt = guess_state(path, start.pose);
        add_bow(path, bow, &xt);
      }
      SolveReport rep = backend.solve(path, &xt);
      ++out.steps;
      iterations += rep.iterations;
      if (rep.converged()) {
        x_prev = x;
        lam_prev = lam;
        x = xt;
        lam = lt;
        out.report = rep;
        h = std::min(opt.max_step, 1.5 * h);
      } else {
        h *= 0.5;
        if (h < opt.min_step) {
          out.report = rep;
          std::ostringstream os;
          os << "continuation from the straight configuration stalled " << (leg + lam) / legs
             << " of the way to the inputs (last solve: " << rep.message
             << "); no equilibrium may exist there, or it is not connected to the straight one";
          out.report.message = os.str();
          return out;
        }
      }
    }
  }
  out.report.iterations = iterations;
  std::ostringstream os;
  os << "converged by continuation from the straight configuration in " << out.steps << " steps, "
     << iterations << " iterations in all; |r|_inf = " << out.report.residual_inf;
  out.report.message = os.str();
  out.state = x;
  return out;
}

}  // namespace

ForwardResult solve_forward(const Model& model, const Inputs& inputs, const Wrench& load,
                            const ForwardSolveOptions& opt) {
  const auto t0 = Clock::now();
  std::string why;
  if (!opt.validate(&why)) throw std::invalid_argument(why);
  std::unique_ptr<ForwardBackend> backend = make_forward_backend(opt.solver, opt.backend);
  ForwardEquilibrium problem(model, inputs, load);
  ForwardResult result;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto accept = [&](ForwardResult& r) {
    r.analysis = analyze_forward_state(problem, r.state);
    if (opt.require_stable && !r.analysis.stable) {
      r.report.status = SolveStatus::kUnstable;
      std::ostringstream os;
      os << "the equilibrium found is unstable (stability margin " << r.analysis.stability_margin << ")";
      r.report.message = os.str();
    }
  };

  if (opt.guess_pose) {
    result.state = guess_state(problem, *opt.guess_pose);
    result.report = backend->solve(problem, &result.state);
    if (result.report.converged()) accept(result);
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
  Inputs psi_first = start.inputs, q_first = start.inputs;
  for (int j = 0; j < kNumLimbs; ++j) {
    psi_first(2 * j + 1) = inputs(2 * j + 1);
    q_first(2 * j) = inputs(2 * j);
  }
  const std::vector<std::vector<Inputs>> paths{{}, {psi_first}, {q_first}};
  static const std::array<std::array<int, 3>, 8> kBows{{{1, 1, 1}, {-1, -1, -1}, {1, -1, 1}, {-1, 1, -1},
                                                        {1, 1, -1}, {-1, -1, 1}, {1, -1, -1}, {-1, 1, 1}}};
  std::optional<ForwardResult> unstable, stalled;
  bool found = false;
  int total_steps = 0, total_iterations = 0;
  for (const auto& waypoints : paths) {
    for (const auto& bow : kBows) {
      PathOutcome path = continue_from_straight(*backend, problem, start, waypoints, bow, opt);
      total_steps += path.steps;
      total_iterations += path.report.iterations;
      ForwardResult r;
      r.report = path.report;
      r.state = path.state;
      if (!r.report.converged()) {
        if (!stalled) stalled = r;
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
    if (found) break;
  }
  if (!found) result = unstable ? *unstable : *stalled;
  result.continuation_steps = total_steps;
  result.report.iterations = total_iterations;
  result.report.solver = backend->name();
  result.report.time_s = elapsed();
  return result;
}

}  // namespace ppcm
