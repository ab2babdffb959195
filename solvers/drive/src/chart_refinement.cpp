#include "chart_refinement.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

#include "ppcm/core/configuration.hpp"

namespace ppcm::drive_detail {

namespace {

// B with its least eigenvalue lifted to 1e-8 of its largest |eigenvalue|
// (*largest, if asked): positive definite, and B itself where it is so by
// that margin already.
template <typename Matrix>
Matrix lifted_to_positive_definite(const Matrix& B, double* largest = nullptr) {
  const Eigen::VectorXd e = Eigen::SelfAdjointEigenSolver<Matrix>(B, Eigen::EigenvaluesOnly).eigenvalues();
  const double top = std::max(e.cwiseAbs().maxCoeff(), 1e-300);
  if (largest) *largest = top;
  Matrix A = B;
  A.diagonal().array() += std::max(0.0, 1e-8 * top - e.minCoeff());
  return A;
}

// Input i in the input metric: q in characteristic lengths, psi in rad.
double input_scale(const InverseEquilibrium& problem, int i) {
  return i % 2 == 0 ? problem.manipulator()->characteristic_length : 1.0;
}

// Input i's distances to its lower and upper limits (input metric).
std::pair<double, double> limit_distances(const InverseEquilibrium& problem, const Inputs& u, int i) {
  const Range& range = i % 2 == 0 ? problem.model().prismatic_limits : problem.model().revolute_limits;
  return {(u(i) - range.min) / input_scale(problem, i), (range.max - u(i)) / input_scale(problem, i)};
}

// Input i is at (within 1e-3 of) a limit and a change du takes it out
// through that limit.
bool leaves_through_limit(const InverseEquilibrium& problem, const Inputs& u, int i, double du) {
  const auto [to_min, to_max] = limit_distances(problem, u, i);
  return (to_min < 1e-3 && du < 0) || (to_max < 1e-3 && du > 0);
}

// An orthonormal basis (3 x k) of the directions that `rows` (h x 3) do not
// move: all three where there are no rows, none where they have rank 3.
Eigen::MatrixXd null_space_of(const Eigen::MatrixXd& rows) {
  if (rows.rows() == 0) return Eigen::MatrixXd::Identity(3, 3);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(rows);
  if (lu.rank() >= 3) return Eigen::MatrixXd(3, 0);
  return lu.kernel().householderQr().householderQ() * Eigen::MatrixXd::Identity(3, 3 - lu.rank());
}

// The minimiser of 1/2 a^T A a + g^T a subject to rows a = target: the
// least-norm a_p of the constraint plus the model's minimiser in their null
// space (*free: its orthonormal basis, 3 x k), where A is lifted to
// positive definite if it is not.
Eigen::Vector3d constrained_step(const Eigen::Matrix3d& A, const Eigen::Vector3d& g, const Eigen::MatrixXd& rows,
                                 const Eigen::VectorXd& target, Eigen::MatrixXd* free) {
  const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(rows);
  const Eigen::Vector3d a_p = cod.solve(target);
  *free = null_space_of(rows);
  if (free->cols() == 0) return a_p;
  const Eigen::MatrixXd reduced = lifted_to_positive_definite(Eigen::MatrixXd(free->transpose() * A * *free));
  return a_p + *free * reduced.ldlt().solve(-free->transpose() * (g + A * a_p));
}

// A step in the tangent coordinates that respects the input limits.
struct LimitedStep {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  std::vector<int> held;     // inputs held at a limit (indices into the inputs)
  std::vector<double> side;  // +1: at its upper limit, -1: at its lower one
  std::vector<double> to_limit;  // each one's signed distance to that limit (input metric)
  Eigen::MatrixXd free;      // the directions left free (3 x k; all three when none is held)
  double gap = 0.0;          // the largest distance of a held input from its limit (input metric)
};

// The step -A^-1 g in the tangent coordinates (A positive definite), with
// the inputs at (within 1e-3 of) a limit whose step would cross it held:
// the step keeps their rows of M = d inputs / d tangent coordinates at
// `approach` (in [0, 1)) times their distance to the limit (0: where they
// are, to first order), and minimises the model in the null space of
// those rows (an active set), so that a refinement slides along a limit
// instead of stopping at it. `curvature` (if not null): the second-order
// change of each input along the step, taken off the held ones' target (a
// second-order correction: a curved limit is then not crossed).
LimitedStep step_within_limits(const InverseEquilibrium& problem, const Eigen::Matrix3d& A, const Eigen::Vector3d& g,
                               const Eigen::Matrix<double, 6, 3>& M, const Inputs& u, double approach = 0.0,
                               const Inputs* curvature = nullptr) {
  LimitedStep s;
  s.a = A.ldlt().solve(-g);
  s.free = Eigen::Matrix3d::Identity();
  std::vector<double> to_limit;  // per held input: its (signed) distance to the limit it is held at
  // Holding some inputs changes the step of the others: up to three rounds.
  for (int pass = 0; pass < 3; ++pass) {
    bool added = false;
    for (int i = 0; i < 6; ++i) {
      if (std::find(s.held.begin(), s.held.end(), i) != s.held.end()) continue;
      const double du = M.row(i).dot(s.a);
      if (leaves_through_limit(problem, u, i, du)) {
        const auto [to_min, to_max] = limit_distances(problem, u, i);
        s.held.push_back(i);
        s.side.push_back(du > 0 ? 1.0 : -1.0);
        to_limit.push_back(du > 0 ? to_max : -to_min);
        added = true;
      }
    }
    if (!added) break;
    const int h = int(s.held.size());
    Eigen::MatrixXd rows(h, 3);
    Eigen::VectorXd target(h);
    for (int k = 0; k < h; ++k) {
      rows.row(k) = M.row(s.held[k]);
      target(k) = approach * to_limit[k] - (curvature ? (*curvature)(s.held[k]) : 0.0);
    }
    s.a = constrained_step(A, g, rows, target, &s.free);
    if (s.free.cols() == 0) break;
  }
  s.to_limit = to_limit;
  for (double d : to_limit) s.gap = std::max(s.gap, std::abs(d));
  return s;
}

}  // namespace

bool value_at(const InverseEquilibrium& problem, const InverseObjective& objective, const WrenchChart& chart,
              const ChartPoint& point, const Eigen::VectorXd& y, double* f) {
  Eigen::Matrix3d C;
  if (objective.uses_stiffness() && chart.compliance(point, &C)) return objective.value_at_compliance(C, f);
  return objective.evaluate(problem, y, f, nullptr) && std::isfinite(*f);
}

double refine_in_chart(const InverseEquilibrium& problem, const InverseObjective& objective, ChartWalker& walker,
                       int max_iterations, ChartWrenches* z, bool* stationary) {
  if (stationary) *stationary = false;
  const WrenchChart& chart = walker.chart();
  const ChartWrenches& scale = chart.wrench_scale();
  Eigen::VectorXd r;
  Eigen::MatrixXd J_r_y;
  double mu = 1e-3, gain = 0.0;
  if (!walker.project(z)) return INFINITY;
  Eigen::VectorXd y = chart.inverse_unknowns(*z, walker.point());
  if (!objective.residuals(problem, y, &r, &J_r_y)) return INFINITY;
  double f = 0.5 * r.squaredNorm();
  ChartWrenches z_before = *z;
  // Stops: f <= 1e-20 (a target's relative errors ~1e-10), a stationary
  // point, or an accepted step that gains less than 1e-12 of f.
  for (int it = 0; it < max_iterations && f > 1e-20; ++it) {
    const Eigen::Matrix<double, 6, 3> T = walker.tangent_basis();
    const Eigen::MatrixXd J = J_r_y * chart.inverse_unknowns_jacobian(walker.point()) * scale.asDiagonal() * T;
    const Eigen::Vector3d g = J.transpose() * r;
    const Eigen::Matrix3d H = J.transpose() * J;
    if (g.lpNorm<Eigen::Infinity>() <= 1e-8 * J.lpNorm<Eigen::Infinity>() * r.lpNorm<Eigen::Infinity>()) {
      if (stationary) *stationary = true;
      break;
    }
    const Eigen::Matrix<double, 6, 3> M = walker.input_jacobian() * T;  // input metric per tangent coordinate
    const Inputs u = walker.point().inputs;
    bool accepted = false;
    for (int k = 0; k < 12 && !accepted; ++k) {
      Eigen::Matrix3d A = H;
      A.diagonal() += mu * H.diagonal().cwiseMax(1e-12 * H.diagonal().maxCoeff());
      const Eigen::Vector3d a = step_within_limits(problem, A, g, M, u).a;
      ChartWrenches zt = *z + scale.cwiseProduct(T * a);
      // Trials stay within the input limits (a boundary optimum is left to
      // the backend's polish, which has the bounds).
      if (!walker.project(&zt) || !inputs_within_limits(problem.model(), walker.point().inputs)) {
        mu *= 4;
        continue;
      }
      // The trial's value from the chart's compliance where it can (1/2 |r|^2
      // is the objective's value).
      const Eigen::VectorXd yt = chart.inverse_unknowns(zt, walker.point());
      double f_trial;
      if (value_at(problem, objective, chart, walker.point(), yt, &f_trial) && f_trial < f) {
        z_before = *z;
        *z = zt;
        y = yt;
        accepted = true;
        mu = std::max(mu / 3, 1e-9);
        gain = f - f_trial;
      } else {
        mu *= 4;
      }
    }
    if (!accepted) break;
    walker.project(z);  // leaves the walker's point at z
    // Where the residuals cannot be evaluated there (a compliance the chart
    // has but the KKT system refuses as singular), the last point stands.
    if (!objective.residuals(problem, y, &r, &J_r_y)) {
      *z = z_before;
      break;
    }
    f = 0.5 * r.squaredNorm();
    if (gain <= 1e-12 * (f + gain)) break;
  }
  if (stationary && f <= 1e-20) *stationary = true;
  walker.project(z);
  return f;
}

double newton_in_chart(const InverseEquilibrium& problem, const InverseObjective& objective, ChartWalker& walker,
                       int max_iterations, ChartWrenches* z, bool* stationary) {
  if (stationary) *stationary = false;
  const WrenchChart& chart = walker.chart();
  const ChartWrenches& scale = chart.wrench_scale();
  Eigen::VectorXd grad_y;
  // f and its gradient in the tangent coordinates at zp, the walker's
  // point (T: the tangent basis there).
  const auto gradient_at = [&](const ChartWrenches& zp, double* f, Eigen::Vector3d* g,
                               Eigen::Matrix<double, 6, 3>* T) {
    const Eigen::VectorXd y = chart.inverse_unknowns(zp, walker.point());
    if (!objective.evaluate(problem, y, f, &grad_y) || !std::isfinite(*f)) return false;
    *T = walker.tangent_basis();
    *g = T->transpose() * scale.cwiseProduct(chart.inverse_unknowns_jacobian(walker.point()).transpose() * grad_y);
    return g->allFinite();
  };
  if (!walker.project(z)) return INFINITY;
  double f;
  Eigen::Vector3d g;
  Eigen::Matrix<double, 6, 3> T;
  if (!gradient_at(*z, &f, &g, &T)) return INFINITY;
  // The difference step in the tangent coordinates (scaled wrenches, where
  // the set bends over a few units): the gradient is exact to ~1e-11 (the
  // projection's tolerance), so the Hessian to ~1e-7 and O(h).
  constexpr double h = 1e-4;
  double mu = 0.0;  // Levenberg damping, relative to the Hessian's scale
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::Matrix<double, 6, 3> M = walker.input_jacobian() * T;  // at z: the inputs' gradients (rows)
    const Inputs u = walker.point().inputs;
    // Differences along T of the gradient, and of the inputs' gradients (a
    // limit's own curvature on the set), each carried back onto T.
    Eigen::Matrix3d H;
    std::array<Eigen::Matrix3d, 6> H_u;
    for (int j = 0; j < 3; ++j) {
      ChartWrenches zj = *z + scale.cwiseProduct(h * T.col(j));
      double fj;
      Eigen::Vector3d gj;
      Eigen::Matrix<double, 6, 3> Tj;
      if (!walker.project(&zj) || !gradient_at(zj, &fj, &gj, &Tj)) {
        walker.project(z);
        return f;
      }
      const Eigen::Matrix3d back = T.transpose() * Tj;
      H.col(j) = (back * gj - g) / h;
      const Eigen::Matrix<double, 6, 3> Mj = walker.input_jacobian() * Tj * back.transpose();
      for (int i = 0; i < 6; ++i) H_u[i].col(j) = (Mj.row(i) - M.row(i)).transpose() / h;
    }
    H = (0.5 * (H + H.transpose())).eval();
    double h_scale;
    const Eigen::Matrix3d A_H = lifted_to_positive_definite(H, &h_scale);
    const LimitedStep held = step_within_limits(problem, A_H, g, M, u);
    // Where inputs are held at a limit, the Hessian of the Lagrangian
    // f + sum lambda_k side_k u_k (its multipliers from g + sum lambda_k
    // side_k grad u_k = 0): on the limit's face it is the curvature of f.
    // An input whose multiplier has the wrong sign, or is negligible (below
    // 1e-6 of the largest: the gradient does not push it), is released
    // for the step (kept: those that stay held).
    Eigen::Matrix3d H_L = H;
    Eigen::VectorXd multipliers;
    std::vector<int> kept;
    if (!held.held.empty()) {
      Eigen::MatrixXd outward(3, held.held.size());  // grad (side_k u_k)
      for (size_t k = 0; k < held.held.size(); ++k) outward.col(k) = held.side[k] * M.row(held.held[k]).transpose();
      multipliers = outward.completeOrthogonalDecomposition().solve(Eigen::VectorXd(-g));
      const double largest = multipliers.cwiseAbs().maxCoeff();
      for (int k = 0; k < int(held.held.size()); ++k) {
        if (!(multipliers(k) > 1e-6 * largest)) continue;
        kept.push_back(k);
        H_L += multipliers(k) * held.side[k] * 0.5 * (H_u[held.held[k]] + H_u[held.held[k]].transpose());
      }
    }
    // Stationary: in the directions the limits that count (kept) leave
    // free, a positive definite Hessian (of the Lagrangian) whose Newton
    // step predicts a decrease below 1e-12 of |f|; the kept inputs lie on
    // their limits (within 1e-11) with positive multipliers (the gradient
    // pushes them out). A held input whose multiplier does not count is
    // tested as free: where it sits off its limit with the gradient not
    // pushing it (measured: 2e-4 off, multiplier 1e-11), the point is a
    // minimum of the limits that count, which requiring every held input's
    // multiplier used to miss (the search then polished for 37 s at n = 1000).
    // escape: at a saddle (a negative curvature in the free directions), the
    // unit direction of the least one, downhill, added to the trials (the
    // lifted Newton step has no part in it where the gradient has none).
    const Eigen::MatrixXd& N = held.free;
    Eigen::MatrixXd kept_rows(kept.size(), 3);
    double kept_gap = 0.0;
    for (size_t q = 0; q < kept.size(); ++q) {
      kept_rows.row(q) = M.row(held.held[kept[q]]);
      kept_gap = std::max(kept_gap, std::abs(held.to_limit[kept[q]]));
    }
    // The free directions' curvature, taken once: the optimality test uses
    // its least eigenvalue where every held input counts, the escape its vector.
    const bool test_in_free = kept.size() == held.held.size();
    const Eigen::MatrixXd N_test = test_in_free ? N : null_space_of(kept_rows);
    const Eigen::MatrixXd H_free = N.transpose() * H_L * N;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> free_eig;
    if (N.cols() > 0) free_eig.compute(H_free);
    Eigen::Vector3d escape = Eigen::Vector3d::Zero();
    bool optimum = true;
    if (N_test.cols() > 0) {
      const Eigen::MatrixXd H_kept = test_in_free ? Eigen::MatrixXd() : Eigen::MatrixXd(N_test.transpose() * H_L * N_test);
      const Eigen::MatrixXd& H_test = test_in_free ? H_free : H_kept;
      const Eigen::VectorXd b = H_test.ldlt().solve(-N_test.transpose() * g);
      const double least =
          test_in_free ? free_eig.eigenvalues()(0)
                       : Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(H_test, Eigen::EigenvaluesOnly).eigenvalues()(0);
      // (1e-6: above the differenced Hessian's error, ~1e-7 of its scale.)
      optimum = least > 1e-6 * h_scale && 0.5 * b.dot(H_test * b) <= 1e-12 * std::abs(f) + 1e-300;
    }
    if (N.cols() > 0 && free_eig.eigenvalues()(0) < -1e-8 * h_scale) {
      escape = (N * free_eig.eigenvectors().col(0)).normalized();
      if (escape.dot(g) > 0) escape = -escape;
      // Not out through a limit that an input is at (within 1e-3).
      for (int i = 0; i < 6; ++i)
        if (leaves_through_limit(problem, u, i, M.row(i).dot(escape))) escape.setZero();
    }
    if (!kept.empty()) optimum = optimum && kept_gap <= 1e-11;
    if (optimum) {
      if (stationary) *stationary = true;
      break;
    }
    // Damped until a trial within the limits descends. Where inputs are
    // held, that set is kept for the trials (and grows by any input a trial
    // took past its limit): each goes most of the way onto its limit (half
    // that after a failed trial, then none), with a second-order correction for
    // the limit's curvature; and H_L need only be positive definite in the
    // free directions (constrained_step lifts it there only: in the held
    // ones the constraint decides the step).
    bool accepted = false;
    ChartWrenches z_before = *z;
    double approach = 0.999;
    std::vector<int> hold;         // the inputs held in the trials
    std::vector<double> hold_to;   // each one's signed distance to its limit (input metric)
    for (int q : kept) {
      hold.push_back(held.held[q]);
      hold_to.push_back(held.to_limit[q]);
    }
    for (int k = 0; k < 12 && !accepted; ++k) {
      const int n_held = int(hold.size());
      Eigen::MatrixXd rows(n_held, 3), free;
      Eigen::VectorXd target(n_held);
      for (int q = 0; q < n_held; ++q) {
        rows.row(q) = M.row(hold[q]);
        target(q) = approach * hold_to[q];
      }
      Eigen::Matrix3d A = n_held == 0 ? A_H : H_L;
      A.diagonal().array() += mu * h_scale;
      const auto step = [&] {
        Eigen::Vector3d a = n_held == 0 ? step_within_limits(problem, A, g, M, u).a
                                        : constrained_step(A, g, rows, target, &free);
        if (k < 6) a += std::ldexp(1.0, -k) * escape;  // then the damped step alone (a noisy curvature)
        if (a.lpNorm<Eigen::Infinity>() > kMaxScaledStep) a *= kMaxScaledStep / a.lpNorm<Eigen::Infinity>();
        return a;
      };
      Eigen::Vector3d a = step();
      if (n_held > 0) {
        for (int q = 0; q < n_held; ++q) target(q) -= 0.5 * a.dot(H_u[hold[q]] * a);
        a = step();
      }
      ChartWrenches zt = *z + scale.cwiseProduct(T * a);
      bool on_rails = walker.project(&zt);
      // A held input that the projection still took past its limit (the
      // differenced curvature is inexact, more so at large n): its target
      // corrected by the measured overshoot, twice at most.
      for (int c = 0; c < 2 && on_rails && n_held > 0 && !inputs_within_limits(problem.model(), walker.point().inputs);
           ++c) {
        for (int q = 0; q < n_held; ++q) {
          const int i = hold[q];
          const double moved = (walker.point().inputs(i) - u(i)) / input_scale(problem, i);
          target(q) -= moved - approach * hold_to[q];
        }
        a = step();
        zt = *z + scale.cwiseProduct(T * a);
        on_rails = walker.project(&zt);
      }
      double f_trial;
      if (on_rails && inputs_within_limits(problem.model(), walker.point().inputs) &&
          value_at(problem, objective, chart, walker.point(), chart.inverse_unknowns(zt, walker.point()), &f_trial) &&
          f_trial < f) {
        z_before = *z;
        *z = zt;
        accepted = true;
        mu /= 4;
      } else {
        mu = std::max(4 * mu, 1e-6);
        approach = k == 0 ? 0.5 * approach : 0.0;  // then held where they are
        // An input the trial took past its limit is held in the next ones.
        const Inputs& ut = walker.point().inputs;
        for (int i = 0; on_rails && i < 6; ++i) {
          const Range& range = i % 2 == 0 ? problem.model().prismatic_limits : problem.model().revolute_limits;
          const bool above = ut(i) > range.max, below = ut(i) < range.min;
          if ((above || below) && std::find(hold.begin(), hold.end(), i) == hold.end()) {
            const auto [to_min, to_max] = limit_distances(problem, u, i);
            hold.push_back(i);
            hold_to.push_back(above ? to_max : -to_min);
          }
        }
      }
    }
    if (!accepted) break;
    // The walker's point is at z (the last trial). Where the gradient cannot
    // be evaluated there (a compliance the chart has but the KKT system
    // refuses as singular), the last point stands.
    const double f_before = f;
    if (!gradient_at(*z, &f, &g, &T)) {
      *z = z_before;
      f = f_before;
      break;
    }
  }
  walker.project(z);  // the differences and trials moved the walker's point
  return f;
}

}  // namespace ppcm::drive_detail
