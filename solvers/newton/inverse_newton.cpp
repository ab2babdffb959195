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
  // The Gauss-Newton step at y (data_ evaluated at y, residual r) towards
  // u_ref in the metric W; false when the linear algebra fails. If
  // round_off is given: how much the objective at y is uncertain because
  // y is an equilibrium only to round-off, |mu o b|_2 (mu the
  // multipliers, b the reduced equations' right-hand side at y).
  bool step(const InverseEquilibrium& problem, const Inputs& u_ref, const Inputs& W, const Eigen::VectorXd& y,
            const Eigen::VectorXd& r, Eigen::VectorXd* dy, double* round_off = nullptr);
  // Newton steps that stay nearest to the current inputs until the
  // equilibrium holds at y; false if it cannot be restored.
  bool restore(const InverseEquilibrium& problem, const Inputs& W, Eigen::VectorXd* y, Eigen::VectorXd* r, int* steps);

  ForwardData data_;
  std::array<LimbElimination, kNumLimbs> elim_;
  // Per limb, T^-1 [J_p^T, K_J,pa, r_theta] (T = K_p - K_J): the joints'
  // response to dF (3 columns), to du_j (2) and to the residual (1), all
  // in one substitution pass (row-major: the pass runs down the rows).
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>, kNumLimbs> response_;
  EquilibratedSolve<Eigen::Matrix<double, 27, 27>> kkt_solve_;
  static constexpr double kMaxUncertainty = 1e-9;  // relative to 1 + f
};

bool InverseNewton::step(const InverseEquilibrium& problem, const Inputs& u_ref, const Inputs& W,
                         const Eigen::VectorXd& y, const Eigen::VectorXd& r, Eigen::VectorXd* dy,
                         double* round_off) {
  const InverseLayout& L = problem.layout();
  const ForwardLayout& FL = problem.forward().layout();
  const int np = L.np;
  // Reduced equations A z = b in z = (du (6), dF (9)), rows: closure (9), platform (3).
  Eigen::Matrix<double, 12, 15> A = Eigen::Matrix<double, 12, 15>::Zero();
  Eigen::Matrix<double, 12, 1> b;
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
    A.block<3, 3>(3 * j, 6 + 3 * j) = Jc * JpR.leftCols<3>();
    A.block<3, 2>(3 * j, 2 * j) = Jc * (JpR.middleCols<2>(3) + Js.leftCols<2>());
    b.segment<3>(3 * j) = -r.segment<3>(FL.closure_row(j)) + Jc * JpR.col(5);
    A.block<3, 3>(9, 6 + 3 * j) = -Eigen::Matrix3d::Identity();
  }
  b.segment<3>(9) = -r.segment<3>(FL.platform_row());
  // min 1/2 (u + du - u_ref)^T W (u + du - u_ref)  s.t.  A z = b
  Eigen::Matrix<double, 27, 27> K = Eigen::Matrix<double, 27, 27>::Zero();
  Eigen::Matrix<double, 27, 1> rhs = Eigen::Matrix<double, 27, 1>::Zero(), sol;
  K.topLeftCorner<6, 6>() = W.asDiagonal();
  K.block<12, 15>(15, 0) = A;
  K.block<15, 12>(0, 15) = A.transpose();
  rhs.head<6>() = -W.cwiseProduct(y.head<6>() - u_ref);
  rhs.tail<12>() = b;
  NewtonStep info;
  kkt_solve_.solve(K, rhs, 1e-13, &sol, &info);
  if (!sol.allFinite()) return false;
  // f* moves by mu . db when the equations move by db (first order); the
  // terms of b are round-off of either sign, so their sum's spread is the
  // 2-norm of the products (|mu|_1 |b|_inf, the worst case, was measured
  // 1e3 to 1e4 times the changes of f actually seen).
  if (round_off) *round_off = sol.tail<12>().cwiseProduct(b).norm();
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
    if (!step(problem, y->head<6>(), W, *y, *r, &dy)) return false;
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
  // the Gauss-Newton step towards the reference (tangent to the solution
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
  objective.evaluate(problem, *y, &f, nullptr);
  // Converged when the tangent step towards the reference vanishes: the
  // projected gradient of `nearest` is zero (first-order optimality).
  const double step_tolerance = 1e-10;
  for (int it = 1; it <= options_.max_iterations; ++it) {
    if (options_.deadline.passed()) return finish(SolveStatus::kTimeLimit, "the time limit ran out");
    double round_off = 0.0;
    if (!problem.evaluate(*y, &r, nullptr, data_) || !step(problem, nearest->reference, W, *y, r, &dy, &round_off))
      return finish(SolveStatus::kNumericalFailure, "the reduced KKT system failed");
    const double size = dy.head<6>().cwiseProduct(sqrtW).lpNorm<Eigen::Infinity>();
    rep.iterations = it;
    if (size <= step_tolerance) {
      std::ostringstream os;
      os << "converged in " << it << " iterations (" << steps << " restoration steps), |r|_inf = " << rep.residual_inf;
      return finish(SolveStatus::kConverged, os.str());
    }
    // What the whole step would gain on the model, 1/2 |du|_W^2 at the
    // model's optimum (with g = W (u - u_ref), -(g . du + 1/2 du^T W du)).
    const Inputs d = y->head<6>() - nearest->reference;
    const Inputs du = dy.head<6>();
    const double predicted = -(W.cwiseProduct(d).dot(du) + 0.5 * du.dot(W.cwiseProduct(du)));
    if (size > radius) dy *= radius / size;
    yt = *y + dy;
    // f(u + D) - f(u) = (d + D/2)^T W D, from the inputs' difference: no
    // cancellation between two values of f, which would lose eps f.
    double change = INFINITY;
    if (restore(problem, W, &yt, &rt, &steps)) {
      const Inputs D = yt.head<6>() - y->head<6>();
      change = (d + 0.5 * D).dot(W.cwiseProduct(D));
    }
    if (change < 0) {
      y->swap(yt);
      objective.evaluate(problem, *y, &f, nullptr);
      rep.residual_inf = rt.lpNorm<Eigen::Infinity>();
      radius = std::min(1.0, 2.0 * radius);
      rep.history.push_back({it, rep.residual_inf, dy.lpNorm<Eigen::Infinity>(), 1.0, false});
    } else {
      // Optimal to round-off when even the whole step's gain is below
      // what the equilibrium's own round-off makes of f at two points:
      // no step can show a decrease any more. Where the strips are
      // straight the equations are nearly singular, mu is huge and the
      // uncertainty (2e-6 and more, measured) certifies nothing: the cap.
      const double uncertainty = 2.0 * round_off;
      const bool certified = uncertainty <= kMaxUncertainty * (1.0 + f);
      if (certified && predicted <= uncertainty) {
        std::ostringstream os;
        os << "converged in " << it << " iterations (" << steps << " restoration steps; optimal to round-off: the "
           << "tangent step of " << size << " in the inputs predicts a change of f by " << -predicted
           << ", within its uncertainty " << uncertainty << "), |r|_inf = " << rep.residual_inf;
        return finish(SolveStatus::kConverged, os.str());
      }
      radius *= 0.25;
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
