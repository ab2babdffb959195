#include "ppcm/solvers/newton/newton_backends.hpp"

#include <chrono>
#include <cmath>
#include <sstream>

#include "ppcm/solvers/equilibrated_solve.hpp"
#include "ppcm/problems/limb_elimination.hpp"

namespace ppcm {
namespace {

class InverseNewton final : public InverseBackend {
 public:
  explicit InverseNewton(const InverseBackendOptions& o) : InverseBackend(o) {}
  std::string name() const override { return "newton"; }
  ObjectiveForms required_forms() const override { return kValueAndGradient | kInputDistance; }

 protected:
  SolveReport run(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y,
                  SolveGuard& finish) override;

 private:
  using Hessian = Eigen::Matrix<double, 15, 15>;
  // The reduced equations A z = b at y (data_ evaluated at y, residual r)
  // in z = (du (6), dF (9)), into A_ and b_.
  void assemble(const InverseEquilibrium& problem, const Eigen::VectorXd& y, const Eigen::VectorXd& r);
  // The step of min g . z + 1/2 z^T H z s.t. A_ z = b_, expanded to every
  // unknown (the joints' by the limb eliminations); its multipliers into
  // mu_. False when the linear algebra fails. If round_off is given: how
  // much the objective at y is uncertain because y is an equilibrium only
  // to round-off, |mu o b|_2.
  bool solve_step(const InverseEquilibrium& problem, const Hessian& H, const Eigen::Matrix<double, 15, 1>& g,
                  Eigen::VectorXd* dy, double* round_off = nullptr);
  // Newton steps that stay nearest to the current inputs until the
  // equilibrium holds at y; false if it cannot be restored.
  bool restore(const InverseEquilibrium& problem, const Inputs& W, Eigen::VectorXd* y, Eigen::VectorXd* r, int* steps);

  ForwardData data_;
  std::array<LimbElimination, kNumLimbs> elim_;
  // Per limb, T^-1 [J_p^T, K_J,pa, r_theta] (T = K_p - K_J): the joints'
  // response to dF (3 columns), to du_j (2) and to the residual (1), all
  // in one substitution pass (row-major: the pass runs down the rows).
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>, kNumLimbs> response_;
  Eigen::Matrix<double, 12, 15> A_;
  Eigen::Matrix<double, 12, 1> b_, mu_;
  EquilibratedSolve<Eigen::Matrix<double, 27, 27>> kkt_solve_;
  static constexpr double kMaxUncertainty = 1e-9;  // relative to 1 + f
};

// Gauss-Newton's Hessian of 1/2 (u - u_ref)^T W (u - u_ref) in z: diag(W, 0).
Eigen::Matrix<double, 15, 15> gauss_newton_hessian(const Inputs& W) {
  Eigen::Matrix<double, 15, 15> H = Eigen::Matrix<double, 15, 15>::Zero();
  H.topLeftCorner<6, 6>() = W.asDiagonal();
  return H;
}

// The objective's gradient in z, (W (u - u_ref), 0).
Eigen::Matrix<double, 15, 1> input_gradient(const Inputs& W, const Inputs& u_ref, const Eigen::VectorXd& y) {
  Eigen::Matrix<double, 15, 1> g = Eigen::Matrix<double, 15, 1>::Zero();
  g.head<6>() = W.cwiseProduct(y.head<6>() - u_ref);
  return g;
}

// z = (u, F_1, F_2, F_3) of the unknowns y.
Eigen::Matrix<double, 15, 1> reduced_of(const InverseLayout& L, const Eigen::VectorXd& y) {
  Eigen::Matrix<double, 15, 1> z;
  z.head<6>() = y.head<6>();
  for (int j = 0; j < kNumLimbs; ++j) z.segment<3>(6 + 3 * j) = y.segment<3>(L.wrench(j));
  return z;
}

// Damped BFGS (Powell): H learns the Lagrangian's curvature from a step s
// and the change q of the Lagrangian's gradient along it, staying positive
// semi-definite (where s^T q is small or negative, q is blended with H s).
// H keeps rank 6 + the updates; the KKT system needs it positive definite
// on the tangent space only, where diag(W, 0) is. False: no update (s is
// not seen by H).
bool damped_bfgs_update(Eigen::Matrix<double, 15, 15>* H, const Eigen::Matrix<double, 15, 1>& s,
                        const Eigen::Matrix<double, 15, 1>& q) {
  const Eigen::Matrix<double, 15, 1> Hs = *H * s;
  const double sHs = s.dot(Hs);
  if (!(sHs > 1e-12 * H->norm() * s.squaredNorm())) return false;
  const double sq = s.dot(q);
  const double theta = sq >= 0.2 * sHs ? 1.0 : 0.8 * sHs / (sHs - sq);
  const Eigen::Matrix<double, 15, 1> v = theta * q + (1.0 - theta) * Hs;
  *H += v * v.transpose() / s.dot(v) - Hs * Hs.transpose() / sHs;
  return true;
}

void InverseNewton::assemble(const InverseEquilibrium& problem, const Eigen::VectorXd& y, const Eigen::VectorXd& r) {
  const InverseLayout& L = problem.layout();
  const ForwardLayout& FL = problem.forward().layout();
  const int np = L.np;
  // Rows: closure (9), platform (3).
  A_.setZero();
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector3d F = y.segment<3>(L.wrench(j));
    const auto& Js = data_.kin[j].spatial_jacobian;
    const auto Jp = Js.rightCols(np);
    elim_[j].prepare(problem.forward().chain(j), data_.kin[j], F);
    // Joint rows: T dtheta - J_p^T dF - K_J,pa du_j = -r_theta
    auto& R = response_[j];
    R.resize(np, 6);  // no allocation once sized
    R.leftCols<3>() = Jp.transpose();
    elim_[j].input_coupling(R.middleCols<2>(3));
    R.col(5) = r.segment(FL.joint_row(j), np);
    // Closure rows: Ctheta dtheta + C_u du_j = -r_c, dtheta = X dF + U du_j - Y.
    Eigen::Matrix<double, 3, 6> JpR;
    elim_[j].solve_and_project(R, JpR);
    const Eigen::Matrix3d& Jc = data_.J_closure_tip[j];
    A_.block<3, 3>(3 * j, 6 + 3 * j) = Jc * JpR.leftCols<3>();
    A_.block<3, 2>(3 * j, 2 * j) = Jc * (JpR.middleCols<2>(3) + Js.leftCols<2>());
    b_.segment<3>(3 * j) = -r.segment<3>(FL.closure_row(j)) + Jc * JpR.col(5);
    A_.block<3, 3>(9, 6 + 3 * j) = -Eigen::Matrix3d::Identity();
  }
  b_.segment<3>(9) = -r.segment<3>(FL.platform_row());
}

bool InverseNewton::solve_step(const InverseEquilibrium& problem, const Hessian& H,
                               const Eigen::Matrix<double, 15, 1>& g, Eigen::VectorXd* dy, double* round_off) {
  const InverseLayout& L = problem.layout();
  const int np = L.np;
  Eigen::Matrix<double, 27, 27> K = Eigen::Matrix<double, 27, 27>::Zero();
  Eigen::Matrix<double, 27, 1> rhs, sol;
  K.topLeftCorner<15, 15>() = H;
  K.block<12, 15>(15, 0) = A_;
  K.block<15, 12>(0, 15) = A_.transpose();
  rhs.head<15>() = -g;
  rhs.tail<12>() = b_;
  NewtonStep info;
  kkt_solve_.solve(K, rhs, 1e-13, &sol, &info);
  if (!sol.allFinite()) return false;
  mu_ = sol.tail<12>();
  // f* moves by mu . db when the equations move by db (first order); the
  // terms of b are round-off of either sign, so their sum's spread is the
  // 2-norm of the products (|mu|_1 |b|_inf, the worst case, was measured
  // 1e3 to 1e4 times the changes of f actually seen).
  if (round_off) *round_off = mu_.cwiseProduct(b_).norm();
  dy->resize(L.size());
  dy->head<6>() = sol.head<6>();
  for (int j = 0; j < kNumLimbs; ++j) {
    dy->segment<3>(L.wrench(j)) = sol.segment<3>(6 + 3 * j);
    const auto& R = response_[j];
    dy->segment(L.theta(j), np).noalias() =
        R.leftCols<3>() * sol.segment<3>(6 + 3 * j) + R.middleCols<2>(3) * sol.segment<2>(2 * j) - R.col(5);
  }
  return true;
}

bool InverseNewton::restore(const InverseEquilibrium& problem, const Inputs& W, Eigen::VectorXd* y, Eigen::VectorXd* r,
                            int* steps) {
  Eigen::VectorXd dy, yt, rt;
  if (!problem.evaluate(*y, r, nullptr, data_)) return false;
  // Newton converges quadratically here, so iterate well below the
  // tolerance (to round-off, 1e-14): the inputs then move by round-off only,
  // and the objective's decrease along a tiny step stays measurable.
  for (int k = 0; k < 30; ++k) {
    const double r0 = r->lpNorm<Eigen::Infinity>();
    if (r0 <= 1e-14) break;
    assemble(problem, *y, *r);
    if (!solve_step(problem, gauss_newton_hessian(W), Eigen::Matrix<double, 15, 1>::Zero(), &dy)) return false;
    ++*steps;
    double alpha = 1.0;
    while (!(problem.evaluate(yt = *y + alpha * dy, &rt, nullptr, data_) && rt.lpNorm<Eigen::Infinity>() < r0)) {
      alpha *= 0.5;
      if (alpha < 1e-4) break;
    }
    if (alpha < 1e-4) break;  // at round-off, or stuck: the tolerance decides
    y->swap(yt);
    r->swap(rt);
  }
  problem.evaluate(*y, r, nullptr, data_);
  return r->lpNorm<Eigen::Infinity>() <= options_.constraint_tolerance;
}

SolveReport InverseNewton::run(const InverseEquilibrium& problem, const InverseObjective& objective,
                               Eigen::VectorXd* y, SolveGuard& finish) {
  // A feasible-path method: restore the equilibrium, then repeatedly take
  // the quasi-Newton step towards the reference (tangent to the solution
  // set at a feasible point), capped to a trust radius in the metric W,
  // restore the equilibrium, and keep the step if the objective decreased.
  SolveReport& rep = finish.report();
  const InputDistance* nearest = objective.input_distance();
  if (!nearest)
    return finish(SolveStatus::kInvalidOptions,
                  "the newton inverse backend needs an input-distance objective such as 'nearest', not '" +
                      objective.name() + "'");
  if (data_.kin[0].spatial_jacobian.cols() != problem.forward().chain(0).num_joints()) data_ = problem.make_data();
  const Inputs& W = nearest->weights;
  const Inputs sqrtW = W.cwiseSqrt();
  Eigen::VectorXd r, dy, yt, rt;
  int steps = 0;
  if (!restore(problem, W, y, &r, &steps))
    return finish(SolveStatus::kNoProgress, "the equilibrium at the pose cannot be restored from the start");
  rep.residual_inf = r.lpNorm<Eigen::Infinity>();
  rep.iterations = steps;
  if (options_.stop_when_feasible) return finish(SolveStatus::kConverged, "feasible");
  double f = 0.0, radius = 0.25;
  if (!objective.evaluate(problem, *y, &f, nullptr))
    return finish(SolveStatus::kNumericalFailure, "the objective cannot be evaluated at the start");
  // Gauss-Newton's diag(W, 0) to start; then the Lagrangian's curvature
  // (the solution set's, weighted by the multipliers) learnt from the
  // steps taken. Without it the whole steps overshoot where the set is
  // curved and the multipliers large, and the solve crawls.
  // Every converged stop is confirmed on Gauss-Newton's own step (the projected
  // gradient in the metric W), so that a learnt H, however far off, cannot
  // fake one: where it would stop, H goes back to diag(W, 0) and the step
  // is taken again.
  const Hessian H0 = gauss_newton_hessian(W);
  Hessian H = H0;
  bool learnt = false;  // H != H0
  bool learn = false;   // an accepted step waits for its curvature update
  // Learnt only once a step has been refused, i.e. once Gauss-Newton's
  // model has shown itself wrong: near the reference (tracking) its
  // multipliers are small and it converges fast, and a learnt H would cost
  // a confirming solve at the end.
  bool model_failed = false;
  Eigen::Matrix<double, 15, 1> s_last, lagrangian_gradient_last;
  Eigen::Matrix<double, 12, 1> mu_last;
  const auto confirm_on_gauss_newton = [&] {
    H = H0;
    learnt = false;
    learn = false;
  };
  // Converged when the tangent step towards the reference vanishes: the
  // projected gradient of `nearest` is zero (first-order optimality).
  const double step_tolerance = 1e-10;
  for (int it = 1; it <= options_.max_iterations; ++it) {
    if (options_.deadline.passed()) return finish(SolveStatus::kTimeLimit, "the time limit ran out");
    if (!problem.evaluate(*y, &r, nullptr, data_))
      return finish(SolveStatus::kNumericalFailure, "the equilibrium equations cannot be evaluated");
    assemble(problem, *y, r);
    const Eigen::Matrix<double, 15, 1> g = input_gradient(W, nearest->reference, *y);
    if (learn) {
      // The change of g + A^T mu along the last step, at the step's mu.
      if (damped_bfgs_update(&H, s_last, g + A_.transpose() * mu_last - lagrangian_gradient_last)) learnt = true;
      learn = false;
    }
    double round_off = 0.0;
    bool solved = solve_step(problem, H, g, &dy, &round_off);
    if (!solved && learnt) {  // a learnt H the KKT system cannot take: back to Gauss-Newton's
      confirm_on_gauss_newton();
      solved = solve_step(problem, H, g, &dy, &round_off);
    }
    if (!solved) return finish(SolveStatus::kNumericalFailure, "the reduced KKT system failed");
    double size = dy.head<6>().cwiseProduct(sqrtW).lpNorm<Eigen::Infinity>();
    if (size <= step_tolerance && learnt) {  // confirmed from the same equations
      confirm_on_gauss_newton();
      if (!solve_step(problem, H, g, &dy, &round_off))
        return finish(SolveStatus::kNumericalFailure, "the reduced KKT system failed");
      size = dy.head<6>().cwiseProduct(sqrtW).lpNorm<Eigen::Infinity>();
    }
    // Kept before the restoration below reassembles A_ and mu_.
    const Eigen::Matrix<double, 12, 1> mu = mu_;
    const Eigen::Matrix<double, 15, 1> lagrangian_gradient = g + A_.transpose() * mu;
    rep.iterations = it;
    if (size <= step_tolerance) {
      std::ostringstream os;
      os << "converged in " << it << " iterations (" << steps << " restoration steps), |r|_inf = " << rep.residual_inf;
      return finish(SolveStatus::kConverged, os.str());
    }
    // What the whole step would gain on the model: with H dz + A^T mu = -g
    // and A dz = b, -(g . dz + 1/2 dz^T H dz) = 1/2 dz^T H dz + mu . b.
    // The second term is the gain of restoring b, itself round-off (and
    // measured to dominate near the optimum), so only the first counts.
    const Inputs d = y->head<6>() - nearest->reference;
    const Eigen::Matrix<double, 15, 1> dz = reduced_of(problem.layout(), dy);
    const double predicted = 0.5 * dz.dot(H * dz);
    const double t = size > radius ? radius / size : 1.0;  // the trial's share of the whole step
    if (t < 1.0) dy *= t;
    yt = *y + dy;
    // f(u + D) - f(u) = (d + D/2)^T W D, from the inputs' difference: no
    // cancellation between two values of f, which would lose eps f.
    double change = INFINITY;
    if (restore(problem, W, &yt, &rt, &steps)) {
      const Inputs D = yt.head<6>() - y->head<6>();
      change = (d + 0.5 * D).dot(W.cwiseProduct(D));
    }
    // Optimal to round-off when even the best this step can give is below
    // what the equilibrium's own round-off makes of f at two points: no
    // step can show a decrease any more. Where the strips are straight the
    // equations are nearly singular, mu is huge and the uncertainty (2e-6
    // and more, measured) certifies nothing: the cap.
    const double uncertainty = 2.0 * round_off;
    const bool certified = uncertainty <= kMaxUncertainty * (1.0 + f);
    // And only a step already first-order small is judged so: below
    // 1e-6 (1 + |g|_W^-1), |g|_W^-1 = sqrt(2 f) (as ceres' 1e-6 relative
    // gradient test where f is not small; absolute near the reference,
    // where tracking starts). A refused large step can measure any
    // curvature, e.g. where the equations are nearly singular.
    const bool first_order_small = size <= 1e-6 * (1.0 + std::sqrt(2.0 * f));
    if (change < 0) {
      s_last = reduced_of(problem.layout(), yt) - reduced_of(problem.layout(), *y);
      lagrangian_gradient_last = lagrangian_gradient;
      mu_last = mu;
      learn = model_failed && -change > uncertainty;  // a change within round-off says nothing of the curvature
      y->swap(yt);
      if (!objective.evaluate(problem, *y, &f, nullptr))
        return finish(SolveStatus::kNumericalFailure, "the objective cannot be evaluated");
      rep.residual_inf = rt.lpNorm<Eigen::Infinity>();
      radius = std::min(1.0, 2.0 * radius);
      rep.history.push_back({it, rep.residual_inf, dy.lpNorm<Eigen::Infinity>(), t, false});
    } else {
      // The best along this step: the model's gain, or less where this
      // refused trial measured more curvature than the model has. With the
      // slope G = 2 predicted, change = -G t + C t^2 / 2 gives C, and the
      // best is G^2 / (2 C). Only a change well beyond round-off (10 times
      // its spread: that is not a bound) measures C.
      model_failed = true;
      double best = predicted;
      if (std::isfinite(change) && change > 10.0 * uncertainty) {
        const double G = 2.0 * predicted;
        const double C = 2.0 * (change + G * t) / (t * t);
        best = std::min(best, G * G / (2.0 * C));
      }
      const bool at_round_off = certified && first_order_small && best <= uncertainty;
      if (at_round_off && learnt) {
        confirm_on_gauss_newton();
        continue;
      }
      if (at_round_off) {
        std::ostringstream os;
        os << "converged in " << it << " iterations (" << steps << " restoration steps; optimal to round-off: the "
           << "tangent step of " << size << " in the inputs can lower f by at most " << best
           << ", within its uncertainty " << uncertainty << "), |r|_inf = " << rep.residual_inf;
        return finish(SolveStatus::kConverged, os.str());
      }
      radius *= 0.25;
      if (radius < 1e-12 && learnt) {  // the learnt H misleads: start over from Gauss-Newton's
        confirm_on_gauss_newton();
        radius = 0.25;
        continue;
      }
      if (radius < 1e-12) {
        std::ostringstream os;
        os << "no decrease of the objective along the solution set";
        if (!certified)
          os << " (the equilibrium equations are nearly singular here: f is uncertain by " << uncertainty << ")";
        return finish(SolveStatus::kNoProgress, os.str());
      }
    }
  }
  std::ostringstream os;
  os << "no convergence in " << options_.max_iterations << " iterations, objective " << f;
  return finish(SolveStatus::kIterationLimit, os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_inverse_newton_backend(const InverseBackendOptions& options) {
  return std::make_unique<InverseNewton>(options);
}

}  // namespace ppcm
