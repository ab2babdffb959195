#include "ppcm/solvers/forward_solve.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"

namespace ppcm {

bool ForwardSolveOptions::validate(std::string* why) const {
  std::ostringstream os;
  if (!(initial_step > 0 && initial_step <= 1)) os << "initial_step must be in (0, 1] (got " << initial_step << ")";
  else if (!(min_step > 0 && min_step <= initial_step)) os << "min_step must be in (0, initial_step] (got " << min_step << ")";
  else if (max_steps < 1) os << "max_steps must be >= 1 (got " << max_steps << ")";
  else if (guess_pose && !guess_pose->allFinite()) os << "the guessed pose is not finite";
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

Eigen::VectorXd guess_state(const ForwardEquilibrium& problem, const Pose& pose) {
  const Model& m = problem.model();
  const ForwardLayout& L = problem.layout();
  Eigen::VectorXd x = problem.straight_state(pose);
  for (int j = 0; j < kNumLimbs; ++j) {
    const double a0 = base_tangent_angle(m.rails[j], revolute_input(problem.inputs(), j));
    const double ac = pose(2) + M_PI / 2 + m.clamp_angles[j];
    const double turn = std::remainder(ac - a0, 2 * M_PI);
    for (int i = 0; i < m.discretization.segments; ++i)
      x(L.theta(j) + passive_revolute_index(m.discretization, i)) = turn / m.discretization.segments;
  }
  return x;
}

EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x) {
  const ForwardLayout& L = problem.layout();
  EnergyEquilibrium energy(problem.model(), problem.inputs(), problem.load());
  Eigen::VectorXd xe(energy.layout().size());
  xe.head(3 * L.np) = x.head(3 * L.np);
  xe.tail<3>() = x.segment<3>(L.pose());
  ForwardData data = problem.make_data();
  problem.evaluate(x, nullptr, nullptr, data);
  Eigen::Matrix<double, 9, 1> lambda;
  for (int j = 0; j < kNumLimbs; ++j) lambda.segment<3>(3 * j) = problem.tip_wrench_about_tip(x, j, data);
  return analyze_equilibrium(energy, xe, lambda);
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

PathOutcome continue_from_straight(ForwardBackend& backend, const ForwardEquilibrium& target,
                                   const StraightConfiguration& start, const std::array<int, 3>& bow,
                                   const ForwardSolveOptions& opt) {
  ForwardEquilibrium path(target.model(), start.inputs, Wrench::Zero());
  Eigen::VectorXd x = path.straight_state(start.pose), x_prev;
  add_bow(path, bow, &x);
  double lam = 0.0, lam_prev = 0.0, h = opt.initial_step;
  PathOutcome out;
  int iterations = 0;
  while (lam < 1.0) {
    if (out.steps >= opt.max_steps) {
      out.report.status = SolveStatus::kIterationLimit;
      std::ostringstream os;
      os << "continuation from the straight configuration used " << opt.max_steps << " steps and reached only "
         << lam << " of the way";
      out.report.message = os.str();
      return out;
    }
    const double lt = std::min(1.0, lam + h);
    path.set_inputs(start.inputs + lt * (target.inputs() - start.inputs));
    path.set_load(lt * target.load());
    Eigen::VectorXd xt = x;
    if (x_prev.size()) xt += (lt - lam) / (lam - lam_prev) * (x - x_prev);  // secant predictor
    SolveReport rep = backend.solve(path, &xt);
    ++out.steps;
    iterations += rep.iterations;
    if (rep.converged()) {
      x_prev = x;
      lam_prev = lam;
      x = xt;
      lam = lt;
      out.report = rep;
      h = std::min(0.5, 1.5 * h);
    } else {
      h *= 0.5;
      if (h < opt.min_step) {
        out.report = rep;
        std::ostringstream os;
        os << "continuation from the straight configuration stalled " << lam
           << " of the way to the inputs (last solve: " << rep.message
           << "); no equilibrium may exist there, or it is not connected to the straight one";
        out.report.message = os.str();
        return out;
      }
    }
  }
  out.report.iterations = iterations;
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
  // Bow patterns tried in turn until the equilibrium reached is stable.
  static const std::array<std::array<int, 3>, 8> kBows{{{1, 1, 1}, {-1, -1, -1}, {1, -1, 1}, {-1, 1, -1},
                                                        {1, 1, -1}, {-1, -1, 1}, {1, -1, -1}, {-1, 1, 1}}};
  std::optional<ForwardResult> unstable;
  int total_steps = 0, total_iterations = 0;
  for (const auto& bow : kBows) {
    PathOutcome path = continue_from_straight(*backend, problem, start, bow, opt);
    total_steps += path.steps;
    total_iterations += path.report.iterations;
    ForwardResult r;
    r.report = path.report;
    r.state = path.state;
    if (!r.report.converged()) {
      result = r;
      break;  // a path that stalls stalls for every bow: the bow is tiny
    }
    accept(r);
    if (r.report.converged()) {
      result = r;
      unstable.reset();
      break;
    }
    if (!unstable) unstable = r;
  }
  if (unstable) result = *unstable;
  result.continuation_steps = total_steps;
  result.report.iterations = total_iterations;
  result.report.solver = backend->name();
  result.report.time_s = elapsed();
  return result;
}

}  // namespace ppcm
