#include "energy_descent.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/reduced_energy_hessian.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

namespace {

// Closure restored to round-off (m, rad): far below the forward tolerance,
// so that the polishing Newton starts on the manifold.
constexpr double kClosureTolerance = 1e-12;
// The reduced gradient [N m per rad; N per m on the pose; an axial joint's
// force in N times sqrt(EI/EA) m, i.e. ~7e-4 N at the default strip] at
// which the descent hands over to Newton: there Newton's region of
// quadratic convergence is reached (measured |r| then ~1e-7), and Newton
// polishes the rest.
constexpr double kGradientTolerance = 1e-7;
// Curvature floor of the modified reduced Hessian [N m/rad]: 1e-6 of a
// joint's EI/l, so that a flat direction gives a bounded step.
constexpr double kCurvatureFloor = 1e-6;
// The dense step (an eigendecomposition of Z^T H Z: O(N^3) time and five
// N x N matrices) is not taken above this many unknowns: it took 0.12 s a
// step at N = 483 (n = 160) here, so about 1 s at 1000, and days at
// n = 5000. Beyond, where the structured step does not apply, the descent
// stops there and says so.
constexpr int kDenseStepLimit = 1000;

struct Manifold {
  const EnergyEquilibrium& energy;
  EnergyData data;
  Eigen::VectorXd c;
  Eigen::MatrixXd A;
  // 1 / the restoration's weights: 1 for the pose and the revolute joints,
  // sqrt(EI/l / k) for a joint of stiffness k. Unweighted, the axial joints
  // (k = EA/l, 5e7 EI/l at 20 segments) took as much of each correction
  // as the bending ones: a step's second-order closure error of 1e-3 m
  // stretched a strip by as much, 40 J of spring energy, and every step
  // of useful size was refused.
  Eigen::VectorXd inverse_weight;

  // Least-squares multipliers at the point A was evaluated at, in the same
  // metric: (A W^-1)^T lambda = W^-1 grad.
  Multipliers multipliers(const Eigen::VectorXd& grad) const {
    return (A * inverse_weight.asDiagonal()).transpose().colPivHouseholderQr().solve(grad.cwiseProduct(inverse_weight));
  }

  // Weighted minimum-norm Gauss-Newton steps onto c = 0; false if it does
  // not converge.
  bool restore(Eigen::VectorXd* z) {
    for (int k = 0; k < 30; ++k) {
      if (!energy.evaluate_constraints(*z, &c, data)) return false;
      if (c.lpNorm<Eigen::Infinity>() <= kClosureTolerance) return true;
      energy.constraint_jacobian(data, &A);
      *z -= inverse_weight.asDiagonal() * (A * inverse_weight.asDiagonal()).completeOrthogonalDecomposition().solve(c);
    }
    return energy.evaluate_constraints(*z, &c, data) && c.lpNorm<Eigen::Infinity>() <= 1e3 * kClosureTolerance;
  }
};

// One step of the descent from z (on the manifold, with least-squares
// multipliers lambda and reduced gradient g = grad - A^T lambda).
struct DescentStep {
  bool at_minimum = false;  // |g| small and no eigenvalue of Z^T H Z below 0: no step
  bool saddle = false;      // |g| small but negative curvature: p is the critical mode
  Eigen::VectorXd p;        // the step, before the trust region
};

// Dense: Z from a QR of A^T, the eigendecomposition of Z^T H Z, and the
// modified Newton step with |eigenvalues| (floored); O(n^3).
void dense_step(const EnergyEquilibrium& energy, const Eigen::VectorXd& z, const Multipliers& lambda,
                Manifold& manifold, const Eigen::VectorXd& grad, double g_inf, DescentStep* out) {
  const int N = energy.layout().size();
  energy.size_data(&manifold.data);  // with the scratch the dense Hessian needs
  Eigen::MatrixXd H;
  energy.lagrangian_hessian(z, lambda, 1.0, manifold.data, &H);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(manifold.A.transpose());
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(N, N);
  const Eigen::MatrixXd Z = Q.rightCols(N - 9);
  const Eigen::VectorXd g = Z.transpose() * grad;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Z.transpose() * H * Z);
  const Eigen::VectorXd& ev = eig.eigenvalues();
  if (g_inf <= kGradientTolerance && ev.minCoeff() > 0) {
    out->at_minimum = true;
    return;
  }
  out->saddle = g_inf <= kGradientTolerance;  // and ev.minCoeff() <= 0
  if (out->saddle) {
    out->p = Z * eig.eigenvectors().col(0);
    return;
  }
  const Eigen::VectorXd mu = ev.cwiseAbs().cwiseMax(kCurvatureFloor);
  out->p = -Z * (eig.eigenvectors() * (eig.eigenvectors().transpose() * g).cwiseQuotient(mu));
}

// Structured (ReducedEnergyHessian, O(n) per factor): where every
// eigenvalue of Z^T H Z exceeds the floor, the Newton step of the reduced
// energy (the dense step's there); otherwise the shifted step
//   p = -Z (Z^T H Z - s I)^-1 Z^T g,  s = lambda_min - max(floor, |lambda_min|),
// whose smallest curvature max(floor, |lambda_min|) is the dense step's
// (the others are raised by -s, where the dense step mirrors only the
// negative ones), and at a saddle the critical mode. False where a factor
// cannot be trusted: the dense step decides then.
bool structured_step(ReducedEnergyHessian& reduced, const Eigen::VectorXd& g, double g_inf, DescentStep* out) {
  const double floor = 1e-14 * reduced.bound();  // the counts' resolution
  // Where a shift's factor is round-off (a pivot within 1e-9 of the terms
  // it is the difference of, terms that grow with ||H||), a shift moved by
  // 1e-9 ||H|| serves as well: upwards for a test "every eigenvalue above
  // s" (a count of 0 there says more), downwards for a step's shift (more
  // definite).
  const double nudge = 1e-9 * reduced.bound();
  if (!reduced.factor_near(kCurvatureFloor, nudge)) return false;
  if (reduced.count() == 0) {  // every eigenvalue above the floor
    out->at_minimum = g_inf <= kGradientTolerance;
    if (out->at_minimum) return true;
    if (!reduced.factor_near(0.0, -nudge)) return false;
    reduced.solve(g, &out->p);
    out->p = -out->p;
    return true;
  }
  double lo = 0, hi = 0;
  if (!reduced.bracket_smallest(kCurvatureFloor, 1e-3, floor, &lo, &hi)) return false;
  if (g_inf <= kGradientTolerance) {
    if (!reduced.factor_near(0.0, nudge)) return false;
    if (reduced.count() == 0) {
      out->at_minimum = true;
      return true;
    }
    double rayleigh = 0;
    out->saddle = true;
    return reduced.lowest_mode(lo, floor, &out->p, &rayleigh) && rayleigh < 0;
  }
  const double s = lo - std::max(kCurvatureFloor, std::abs(lo));
  if (!reduced.factor_near(s, -nudge) || reduced.count() != 0) return false;
  reduced.solve(g, &out->p);
  out->p = -out->p;
  return true;
}

}  // namespace

EnergyDescentOutcome energy_descent(const ForwardEquilibrium& problem, Eigen::VectorXd* x, int max_iterations,
                                    const Deadline& deadline, AnalysisMethod method) {
  EnergyDescentOutcome out;
  const EnergyEquilibrium energy(problem.manipulator(), problem.inputs(), problem.load());
  // Without the m x m scratch (210 MB at n = 5000): only the dense step
  // needs it, and sizes it.
  Manifold manifold{energy, {}, {}, {}, Eigen::VectorXd::Ones(energy.layout().size())};
  energy.size_data(&manifold.data, false);
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::VectorXd& k = problem.chain(j).passive_stiffness;
    const double bending = k(passive_revolute_index(problem.model().discretization, 0));
    manifold.inverse_weight.segment(energy.layout().theta(j), k.size()) = (bending / k.array()).sqrt();
  }
  Eigen::VectorXd z = energy_variables(problem, *x);
  if (!manifold.restore(&z)) {
    out.message = "the closure cannot be restored from the start";
    return out;
  }
  Eigen::VectorXd grad, g;
  Multipliers lambda = Multipliers::Zero();
  ReducedEnergyHessian reduced;
  double V = energy.energy(z), radius = 0.1;
  bool at_saddle_tried = false, refused = false;
  for (out.iterations = 0; out.iterations < max_iterations && !deadline.passed(); ++out.iterations) {
    // Multipliers and reduced gradient at z (on the manifold), in the
    // restoration's metric: W^-1 g = W^-1 (grad - A^T lambda) is the
    // projection of W^-1 grad on the null space of A W^-1, whatever its
    // basis. An axial joint's force [N] so counts times sqrt(EI/EA), the
    // torque-like size the bending joints have; in newtons, the tolerance
    // asked an axial position to ~1e-15 m.
    energy.evaluate_constraints(z, nullptr, manifold.data);
    energy.constraint_jacobian(manifold.data, &manifold.A);
    energy.energy_gradient(z, &grad);
    lambda = manifold.multipliers(grad);
    g = grad;
    g.noalias() -= manifold.A.transpose() * lambda;
    const double g_inf = g.cwiseProduct(manifold.inverse_weight).lpNorm<Eigen::Infinity>();
    DescentStep step;
    // Above the dense step's limit, nearly parallel nearly straight strips
    // are taken as straight all the same: a count one too high at worst
    // (a saddle seen at a minimum: steps refused, not a wrong minimum).
    const bool large = energy.layout().size() > kDenseStepLimit;
    if (!(method == AnalysisMethod::kAutomatic && reduced.prepare(energy, z, lambda, manifold.data, large) &&
          structured_step(reduced, g, g_inf, &step))) {
      if (method == AnalysisMethod::kAutomatic && large) {
        refused = true;
        break;
      }
      step = DescentStep{};
      dense_step(energy, z, lambda, manifold, grad, g_inf, &step);
      ++out.dense_steps;
    }
    if (step.at_minimum) {
      out.reached_minimum = true;
      break;
    }
    Eigen::VectorXd& p = step.p;
    const bool saddle = step.saddle;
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
  lambda = manifold.multipliers(grad);
  *x = forward_state(problem, z, lambda);
  std::ostringstream os;
  os << (out.reached_minimum ? "energy descent reached a minimum" : "energy descent found no minimum") << " in "
     << out.iterations << " iterations (V = " << V << " J" << (at_saddle_tried ? ", left a saddle" : "") << ")";
  if (refused)
    os << ": the O(n) step does not apply there, and the dense one is not taken above " << kDenseStepLimit
       << " unknowns (" << energy.layout().size() << " here)";
  out.message = os.str();
  return out;
}

}  // namespace ppcm
