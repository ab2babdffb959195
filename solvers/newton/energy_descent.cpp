#include "energy_descent.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

namespace {

// Closure restored to round-off (m, rad): far below the forward tolerance,
// so that the polishing Newton starts on the manifold.
constexpr double kClosureTolerance = 1e-12;
// The reduced gradient [N m per rad, N per m] at which the descent hands
// over to Newton: there Newton's region of quadratic convergence is reached
// (measured |r| then ~1e-7).
constexpr double kGradientTolerance = 1e-7;
// Curvature floor of the modified reduced Hessian [N m/rad]: 1e-6 of a
// joint's EI/l, so that a flat direction gives a bounded step.
constexpr double kCurvatureFloor = 1e-6;

struct Manifold {
  const EnergyEquilibrium& energy;
  EnergyData data;
  Eigen::VectorXd c;
  Eigen::MatrixXd A;

  // Minimum-norm Gauss-Newton steps onto c = 0; false if it does not converge.
  bool restore(Eigen::VectorXd* z) {
    for (int k = 0; k < 30; ++k) {
      if (!energy.evaluate_constraints(*z, &c, data)) return false;
      if (c.lpNorm<Eigen::Infinity>() <= kClosureTolerance) return true;
      energy.constraint_jacobian(data, &A);
      *z -= A.completeOrthogonalDecomposition().solve(c);
    }
    return energy.evaluate_constraints(*z, &c, data) && c.lpNorm<Eigen::Infinity>() <= 1e3 * kClosureTolerance;
  }
};

}  // namespace

EnergyDescentOutcome energy_descent(const ForwardEquilibrium& problem, Eigen::VectorXd* x, int max_iterations,
                                    const Deadline& deadline) {
  EnergyDescentOutcome out;
  const EnergyEquilibrium energy(problem.manipulator(), problem.inputs(), problem.load());
  Manifold manifold{energy, energy.make_data(), {}, {}};
  const int N = energy.layout().size();
  Eigen::VectorXd z = energy_variables(problem, *x);
  if (!manifold.restore(&z)) {
    out.message = "the closure cannot be restored from the start";
    return out;
  }
  Eigen::VectorXd grad;
  Eigen::MatrixXd H;
  Multipliers lambda = Multipliers::Zero();
  double V = energy.energy(z), radius = 0.1;
  bool at_saddle_tried = false;
  for (out.iterations = 0; out.iterations < max_iterations && !deadline.passed(); ++out.iterations) {
    // Multipliers, reduced gradient and Hessian at z (on the manifold).
    energy.evaluate_constraints(z, nullptr, manifold.data);
    energy.constraint_jacobian(manifold.data, &manifold.A);
    energy.energy_gradient(z, &grad);
    const Eigen::MatrixXd& A = manifold.A;
    lambda = A.transpose().colPivHouseholderQr().solve(grad);
    energy.lagrangian_hessian(z, lambda, 1.0, manifold.data, &H);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(A.transpose());
    const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(N, N);
    const Eigen::MatrixXd Z = Q.rightCols(N - 9);
    const Eigen::VectorXd g = Z.transpose() * grad;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Z.transpose() * H * Z);
    const Eigen::VectorXd& ev = eig.eigenvalues();
    const double g_inf = g.lpNorm<Eigen::Infinity>();
    if (g_inf <= kGradientTolerance && ev.minCoeff() > 0) {
      out.reached_minimum = true;
      break;
    }
    // The modified Newton step on the reduced energy; at a saddle (no
    // gradient to speak of) the critical mode instead, both ways.
    const Eigen::VectorXd mu = ev.cwiseAbs().cwiseMax(kCurvatureFloor);
    Eigen::VectorXd p = -Z * (eig.eigenvectors() * (eig.eigenvectors().transpose() * g).cwiseQuotient(mu));
    const bool saddle = g_inf <= kGradientTolerance && ev.minCoeff() <= 0;
    if (saddle) p = Z * eig.eigenvectors().col(0);
    double size = p.lpNorm<Eigen::Infinity>();
    if (saddle || size > radius) p *= radius / size;
    bool accepted = false;
    for (const double sign : {1.0, -1.0}) {
      Eigen::VectorXd zt = z + sign * p;
      if (manifold.restore(&zt)) {
        const double Vt = energy.energy(zt);
        if (Vt < V - 1e-15 * std::abs(V)) {
          z = zt;
          V = Vt;
          accepted = true;
          break;
        }
      }
      if (!saddle) break;  // only the critical mode has two ways
    }
    if (saddle) at_saddle_tried = true;
    radius = accepted ? std::min(1.0, 2.0 * radius) : 0.25 * radius;
    if (radius < 1e-12) break;
  }
  out.energy = V;
  energy.evaluate_constraints(z, nullptr, manifold.data);
  energy.constraint_jacobian(manifold.data, &manifold.A);
  energy.energy_gradient(z, &grad);
  lambda = manifold.A.transpose().colPivHouseholderQr().solve(grad);
  *x = forward_state(problem, z, lambda);
  std::ostringstream os;
  os << (out.reached_minimum ? "energy descent reached a minimum" : "energy descent found no minimum") << " in "
     << out.iterations << " iterations (V = " << V << " J" << (at_saddle_tried ? ", left a saddle" : "") << ")";
  out.message = os.str();
  return out;
}

}  // namespace ppcm
