#include "chart_refinement.hpp"

#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "ppcm/core/configuration.hpp"

namespace ppcm::drive_detail {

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
    // Inputs at (within 1e-3 of) a limit whose step would cross it are held
    // there to first order: the step is taken in the null space of their
    // rows of d inputs / d tangent coordinates (an active set), so that the
    // refinement slides along a limit instead of stopping at it.
    const Eigen::Matrix<double, 6, 3> M = walker.input_jacobian() * T;  // input metric per tangent coordinate
    const Inputs u = walker.point().inputs;
    const Model& model = problem.model();
    const double length = problem.manipulator()->characteristic_length;
    bool accepted = false;
    for (int k = 0; k < 12 && !accepted; ++k) {
      Eigen::Matrix3d A = H;
      A.diagonal() += mu * H.diagonal().cwiseMax(1e-12 * H.diagonal().maxCoeff());
      Eigen::Vector3d a = A.ldlt().solve(-g);
      for (int pass = 0; pass < 2; ++pass) {
        std::vector<int> held;
        for (int i = 0; i < 6; ++i) {
          const Range& range = i % 2 == 0 ? model.prismatic_limits : model.revolute_limits;
          const double scale_i = i % 2 == 0 ? length : 1.0;
          const double to_min = (u(i) - range.min) / scale_i, to_max = (range.max - u(i)) / scale_i;
          const double du = M.row(i).dot(a);
          if ((to_min < 1e-3 && du < 0) || (to_max < 1e-3 && du > 0)) held.push_back(i);
        }
        if (held.empty()) break;
        Eigen::MatrixXd rows(held.size(), 3);
        for (size_t h = 0; h < held.size(); ++h) rows.row(h) = M.row(held[h]);
        Eigen::FullPivLU<Eigen::MatrixXd> lu(rows);
        const Eigen::MatrixXd kernel = lu.kernel();
        if (lu.rank() >= 3 || kernel.cols() == 0) {
          a.setZero();
          break;
        }
        const Eigen::MatrixXd N = kernel.colwise().normalized();  // the free directions
        a = N * (N.transpose() * A * N).ldlt().solve(-N.transpose() * g);
      }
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
    if (!objective.residuals(problem, y, &r, &J_r_y)) return INFINITY;
    f = 0.5 * r.squaredNorm();
    if (gain <= 1e-12 * (f + gain)) break;
  }
  if (stationary && f <= 1e-20) *stationary = true;
  walker.project(z);
  return f;
}

}  // namespace ppcm::drive_detail
