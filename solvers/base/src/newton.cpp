#include "ppcm/solvers/newton.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <sstream>

namespace ppcm {

bool NewtonOptions::validate(std::string* why) const {
  // Checked on every solve: the stream is built only for a bad option.
  const bool ok = max_iterations >= 1 && residual_tolerance > 0 && singular_rcond >= 0 && singular_rcond < 1 &&
                  armijo > 0 && armijo < 0.5 && backtrack > 0 && backtrack < 1 && min_step_fraction > 0 &&
                  min_step_fraction < 1 && max_step >= 0;
  if (ok) return true;
  std::ostringstream os;
  if (max_iterations < 1) os << "max_iterations must be >= 1 (got " << max_iterations << ")";
  else if (!(residual_tolerance > 0)) os << "residual_tolerance must be > 0 (got " << residual_tolerance << ")";
  else if (!(singular_rcond >= 0 && singular_rcond < 1)) os << "singular_rcond must be in [0, 1) (got " << singular_rcond << ")";
  else if (!(armijo > 0 && armijo < 0.5)) os << "armijo must be in (0, 0.5) (got " << armijo << ")";
  else if (!(backtrack > 0 && backtrack < 1)) os << "backtrack must be in (0, 1) (got " << backtrack << ")";
  else if (!(min_step_fraction > 0 && min_step_fraction < 1)) os << "min_step_fraction must be in (0, 1) (got " << min_step_fraction << ")";
  else os << "max_step must be >= 0 (got " << max_step << ")";
  if (why) *why = os.str();
  return false;
}

namespace {
// As an ostream's default (6 significant digits), without constructing a
// stream: its construction (the locale) and formatting took about 4 % of
// a warm solve at n = 20.
std::string six_digits(double v) {
  char buf[32];
  const auto end = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 6).ptr;
  return std::string(buf, end);
}
}  // namespace

SolveReport newton_solve(NewtonSystem& system, const NewtonOptions& opt, Eigen::VectorXd* x,
                         NewtonBuffers* buffers) {
  SolveGuard guard("newton");
  if (!guard.open(opt, *x, system.num_unknowns())) return guard.report();
  // Each exit hands the report over (release): no copy of its history.
  const auto finish = [&guard](SolveStatus status, std::string message) {
    return guard.release(status, std::move(message));
  };
  SolveReport& rep = guard.report();
  rep.history.reserve(opt.max_iterations);  // no allocation inside the iterations

  NewtonBuffers own;
  NewtonBuffers& b = buffers ? *buffers : own;
  eigen_assert(x != &b.r && x != &b.dx && x != &b.xt && x != &b.rt);
  Eigen::VectorXd &r = b.r, &dx = b.dx, &xt = b.xt, &rt = b.rt;
  if (!system.residual(*x, &r)) return finish(SolveStatus::kNumericalFailure, "the residual cannot be evaluated at the start");
  rep.residual_inf = r.lpNorm<Eigen::Infinity>();
  for (int it = 1;; ++it) {
    if (rep.residual_inf <= opt.residual_tolerance) {
      return finish(SolveStatus::kConverged, "converged in " + std::to_string(rep.iterations) +
                                                 " iterations, |r|_inf = " + six_digits(rep.residual_inf));
    }
    if (opt.deadline.passed()) {
      std::ostringstream os;
      os << "after " << rep.iterations << " iterations, |r|_inf = " << rep.residual_inf;
      return finish(SolveStatus::kTimeLimit, os.str());
    }
    if (it > opt.max_iterations) {
      std::ostringstream os;
      os << "no convergence in " << opt.max_iterations << " iterations, |r|_inf = " << rep.residual_inf;
      return finish(SolveStatus::kIterationLimit, os.str());
    }
    NewtonStep info;
    if (!system.step(*x, r, &dx, &info) || !dx.allFinite())
      return finish(SolveStatus::kNumericalFailure, "the Newton system could not be solved");
    if (opt.max_step > 0) {
      const double s = dx.lpNorm<Eigen::Infinity>();
      if (s > opt.max_step) dx *= opt.max_step / s;
    }
    // Backtracking on 1/2 |r|^2 against the decrease the linear model predicts.
    const double merit = 0.5 * r.squaredNorm();
    const double predicted = std::max(0.0, merit - info.predicted_merit);
    double alpha = 1.0;
    bool accepted = false;
    while (alpha >= opt.min_step_fraction) {
      xt = *x + alpha * dx;
      if (system.residual(xt, &rt) && 0.5 * rt.squaredNorm() <= merit - opt.armijo * alpha * 2.0 * predicted) {
        accepted = true;
        break;
      }
      alpha *= opt.backtrack;
    }
    if (!accepted) {
      std::ostringstream os;
      os << "no progress after " << rep.iterations << " iterations: the line search found no decrease of |r| (|r|_inf = "
         << rep.residual_inf << "); there may be no equilibrium near the start";
      return finish(SolveStatus::kNoProgress, os.str());
    }
    x->swap(xt);
    r.swap(rt);
    rep.iterations = it;
    rep.residual_inf = r.lpNorm<Eigen::Infinity>();
    rep.history.push_back({it, rep.residual_inf, alpha * dx.lpNorm<Eigen::Infinity>(), alpha, info.minimum_norm});
  }
}

}  // namespace ppcm
