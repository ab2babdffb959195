#include "continuation.hpp"

#include <algorithm>
#include <sstream>

#include "ppcm/core/manipulator.hpp"
#include "ppcm/problems/start_guess.hpp"

namespace ppcm::drive_detail {
namespace {

// An inextensible state (n joints per limb) in the layout with axial
// joints (2n), the strips not stretched; wrenches and pose as they are.
Eigen::VectorXd with_axial_joints(const ForwardEquilibrium& axial, const Eigen::VectorXd& x) {
  const ForwardLayout& L = axial.layout();
  const Discretization& d = axial.model().discretization;
  const int n = d.segments;
  Eigen::VectorXd y = Eigen::VectorXd::Zero(L.size());
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < n; ++i) y(L.theta(j) + passive_revolute_index(d, i)) = x(j * n + i);
  y.tail(12) = x.tail(12);
  return y;
}

PathOutcome continue_on(ForwardBackend& backend, const ForwardEquilibrium& target, const StraightConfiguration& start,
                        const std::vector<Inputs>& waypoints, const std::array<int, 3>& bow,
                        const ContinuationSteps& opt);

}  // namespace

PathOutcome continue_from_straight(ForwardBackend& backend, const ForwardEquilibrium& target,
                                   const StraightConfiguration& start, const std::vector<Inputs>& waypoints,
                                   const std::array<int, 3>& bow, const ContinuationSteps& opt) {
  if (!target.model().discretization.axial_compliance) return continue_on(backend, target, start, waypoints, bow, opt);
  // With axial springs the straight strips stay an equilibrium when the
  // drives move apart: stretched, and compressed by hundreds of newtons
  // (far past buckling). The continuation follows that branch, where the
  // residual cannot fall below ~1e-9, and stalls. The strips barely
  // stretch on the bent branch (EA/l is 5e7 times EI/l at 20 segments),
  // so it goes along with inextensible strips; the answer is polished
  // with the springs.
  Model inextensible = target.model();
  inextensible.discretization.axial_compliance = false;
  ForwardEquilibrium twin(make_manipulator(inextensible), target.inputs(), target.load());
  PathOutcome out = continue_on(backend, twin, start, waypoints, bow, opt);
  out.state = with_axial_joints(target, out.state);
  if (!out.report.converged()) {
    out.report.message = "with inextensible strips: " + out.report.message;
    return out;
  }
  const Eigen::VectorXd inextensible_end = out.state;
  SolveReport polish = backend.solve(target, &out.state);
  out.iterations += polish.iterations;
  if (!polish.converged()) {
    // The inputs were reached, but not with the springs: not a stall of
    // the path (another bow may polish), and the state handed back is the
    // inextensible end, not the failed iterate.
    out.polish_failed = true;
    out.state = inextensible_end;
    out.report = polish;
    out.report.iterations = out.iterations;
    out.report.message = "continuation from the straight configuration with inextensible strips reached the inputs, "
                         "but with the axial springs: " + polish.message;
    return out;
  }
  out.report = polish;
  out.report.iterations = out.iterations;
  std::ostringstream os;
  os << "converged by continuation from the straight configuration (inextensible strips) in " << out.steps
     << " steps, then with the axial springs (" << polish.message << "); " << out.iterations
     << " iterations in all";
  out.report.message = os.str();
  return out;
}

namespace {

PathOutcome continue_on(ForwardBackend& backend, const ForwardEquilibrium& target, const StraightConfiguration& start,
                        const std::vector<Inputs>& waypoints, const std::array<int, 3>& bow,
                        const ContinuationSteps& opt) {
  std::vector<Inputs> corners{start.inputs};
  corners.insert(corners.end(), waypoints.begin(), waypoints.end());
  corners.push_back(target.inputs());
  const int legs = static_cast<int>(corners.size()) - 1;
  ForwardEquilibrium path(target.manipulator(), start.inputs, Wrench::Zero());
  Eigen::VectorXd x = path.straight_state(start.pose);
  PathOutcome out;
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
        out.state = x;
        return out;
      }
      const double lt = lam + h > 1.0 - 1e-9 ? 1.0 : lam + h;  // no sliver of a last step
      path.set_inputs(corners[leg] + lt * (corners[leg + 1] - corners[leg]));
      path.set_load((leg + lt) / legs * target.load());
      // Predictor: the secant through the last two solutions; for the very
      // first step, beam-theory strip shapes at the start pose (the straight
      // state is singular, docs/model.md §14, and a poor start for any bent target).
      Eigen::VectorXd xt = x;
      if (x_prev.size()) {
        xt += (lt - lam) / (lam - lam_prev) * (x - x_prev);
      } else if (leg == 0) {
        xt = guess_state(path, start.pose);
        add_bow(path, bow, &xt, 0.02);
      }
      SolveReport rep = backend.solve(path, &xt);
      ++out.steps;
      out.iterations += rep.iterations;
      if (rep.status == SolveStatus::kTimeLimit) {  // no step size helps
        out.report = rep;
        out.report.message = "the time limit ran out on the continuation from the straight configuration";
        out.state = x;
        return out;
      }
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
          out.state = x;
          return out;
        }
      }
    }
  }
  out.report.iterations = out.iterations;
  std::ostringstream os;
  os << "converged by continuation from the straight configuration in " << out.steps << " steps, " << out.iterations
     << " iterations in all; |r|_inf = " << out.report.residual_inf;
  out.report.message = os.str();
  out.state = x;
  return out;
}

}  // namespace

std::vector<std::vector<Inputs>> continuation_paths(const StraightConfiguration& start, const Inputs& inputs) {
  Inputs psi_first = start.inputs, q_first = start.inputs;
  for (int j = 0; j < kNumLimbs; ++j) {
    psi_first(2 * j + 1) = inputs(2 * j + 1);
    q_first(2 * j) = inputs(2 * j);
  }
  return {{}, {psi_first}, {q_first}};
}

}  // namespace ppcm::drive_detail
