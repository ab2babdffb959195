#include "inverse_newton.hpp"

#include <chrono>
#include <sstream>

#include "equilibrated_solve.hpp"
#include "limb_elimination.hpp"

namespace ppcm {
namespace {

class InverseNewton final : public InverseBackend {
 public:
  explicit InverseNewton(const InverseBackendOptions& o) : options_(o) {}
  std::string name() const override { return "newton"; }
  bool supports(const InverseObjective& objective) const override {
    return dynamic_cast<const NearestObjective*>(&objective) != nullptr;
  }
  SolveReport solve(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y) override;

 private:
  // The step at y; false when the linear algebra fails.
  bool step(const InverseEquilibrium& problem, const NearestObjective& nearest, const Eigen::VectorXd& y,
            const Eigen::VectorXd& r, Eigen::VectorXd* dy);

  InverseBackendOptions options_;
  ForwardData data_;
  std::array<LimbElimination, kNumLimbs> elim_;
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 3>, kNumLimbs> X_;  // T^-1 J_p^T
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 2>, kNumLimbs> U_;  // T^-1 K_J,pa
  std::array<Eigen::VectorXd, kNumLimbs> Y_;                           // T^-1 r_theta
  EquilibratedSolve<Eigen::Matrix<double, 27, 27>> kkt_solve_;
};

bool InverseNewton::step(const InverseEquilibrium& problem, const NearestObjective& nearest, const Eigen::VectorXd& y,
                         const Eigen::VectorXd& r, Eigen::VectorXd* dy) {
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
    X_[j] = Jp.transpose();
    for (int c = 0; c < 3; ++c) elim_[j].solve(X_[j].col(c));
    U_[j] = elim_[j].input_coupling();
    for (int c = 0; c < 2; ++c) elim_[j].solve(U_[j].col(c));
    Y_[j] = r.segment(FL.joint_row(j), np);
    elim_[j].solve(Y_[j]);
    // Closure rows: Ctheta dtheta + C_u du_j = -r_c, dtheta = X dF + U du_j - Y.
    const Eigen::Matrix3d& Jc = data_.J_closure_tip[j];
    A.block<3, 3>(3 * j, 6 + 3 * j) = Jc * (Jp * X_[j]);
    A.block<3, 2>(3 * j, 2 * j) = Jc * (Jp * U_[j] + Js.leftCols<2>());
    b.segment<3>(3 * j) = -r.segment<3>(FL.closure_row(j)) + Jc * (Jp * Y_[j]);
    A.block<3, 3>(9, 6 + 3 * j) = -Eigen::Matrix3d::Identity();
  }
  b.segment<3>(9) = -r.segment<3>(FL.platform_row());
  // min 1/2 (u + du - u_ref)^T W (u + du - u_ref)  s.t.  A z = b
  Eigen::Matrix<double, 27, 27> K = Eigen::Matrix<double, 27, 27>::Zero();
  Eigen::Matrix<double, 27, 1> rhs = Eigen::Matrix<double, 27, 1>::Zero(), sol;
  K.topLeftCorner<6, 6>() = nearest.weights().asDiagonal();
  K.block<12, 15>(15, 0) = A;
  K.block<15, 12>(0, 15) = A.transpose();
  rhs.head<6>() = -nearest.weights().cwiseProduct(y.head<6>() - nearest.reference());
  rhs.tail<12>() = b;
  NewtonStep info;
  kkt_solve_.solve(K, rhs, 1e-13, &sol, &info);
  if (!sol.allFinite()) return false;
  dy->resize(L.size());
  dy->head<6>() = sol.head<6>();
  for (int j = 0; j < kNumLimbs; ++j) {
    dy->segment<3>(L.wrench(j)) = sol.segment<3>(6 + 3 * j);
    dy->segment(L.theta(j), np) = X_[j] * sol.segment<3>(6 + 3 * j) + U_[j] * sol.segment<2>(2 * j) - Y_[j];
  }
  return true;
}

SolveReport InverseNewton::solve(const InverseEquilibrium& problem, const InverseObjective& objective,
                                 Eigen::VectorXd* y) {
  const auto t0 = std::chrono::steady_clock::now();
  SolveReport rep;
  rep.solver = name();
  auto finish = [&](SolveStatus s, const std::string& msg) {
    rep.status = s;
    rep.message = msg;
    rep.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rep;
  };
  const auto* nearest = dynamic_cast<const NearestObjective*>(&objective);
  if (!nearest)
    return finish(SolveStatus::kInvalidOptions, "the newton inverse backend solves only the 'nearest' objective");
  if (data_.kin[0].spatial_jacobian.cols() != problem.forward().chain(0).num_joints()) data_ = problem.make_data();
  Eigen::VectorXd r, dy, yt, rt;
  if (!problem.evaluate(*y, &r, nullptr, data_)) return finish(SolveStatus::kNumericalFailure, "cannot evaluate the start");
  // The objective's own step-size scale: inputs in the units of W.
  const double step_tolerance = 1e-10;
  for (int it = 1; it <= options_.max_iterations; ++it) {
    if (!step(problem, *nearest, *y, r, &dy)) return finish(SolveStatus::kNumericalFailure, "the reduced KKT system failed");
    // Backtrack on the constraint residual only when it grows: Gauss-Newton
    // steps change the objective too, which is not the merit here.
    double alpha = 1.0;
    const double r0 = r.lpNorm<Eigen::Infinity>();
    while (true) {
      yt = *y + alpha * dy;
      if (problem.evaluate(yt, &rt, nullptr, data_) &&
          (rt.lpNorm<Eigen::Infinity>() <= std::max(r0, options_.constraint_tolerance) || alpha < 1e-3))
        break;
      alpha *= 0.5;
      if (alpha < 1e-6) return finish(SolveStatus::kNoProgress, "the step does not reduce the equilibrium residual");
    }
    y->swap(yt);
    r.swap(rt);
    rep.iterations = it;
    rep.residual_inf = r.lpNorm<Eigen::Infinity>();
    const double du = (alpha * dy.head<6>()).cwiseProduct(nearest->weights().cwiseSqrt()).lpNorm<Eigen::Infinity>();
    rep.history.push_back({it, rep.residual_inf, alpha * dy.lpNorm<Eigen::Infinity>(), alpha, false});
    if (rep.residual_inf <= options_.constraint_tolerance && du <= step_tolerance) {
      std::ostringstream os;
      os << "converged in " << it << " iterations, |r|_inf = " << rep.residual_inf;
      return finish(SolveStatus::kConverged, os.str());
    }
  }
  // data_ holds the kinematics of the last evaluation, at *y.
  std::ostringstream os;
  os << "no convergence in " << options_.max_iterations << " iterations, |r|_inf = " << rep.residual_inf;
  return finish(SolveStatus::kIterationLimit, os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_inverse_newton_backend(const InverseBackendOptions& options) {
  return std::make_unique<InverseNewton>(options);
}

}  // namespace ppcm
