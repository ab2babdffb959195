#include "chart_walker.hpp"

#include <cmath>

#include <Eigen/LU>
#include <Eigen/QR>

#include "ppcm/core/configuration.hpp"

namespace ppcm::drive_detail {

using Vector6d = Eigen::Matrix<double, 6, 1>;

ChartWalker::ChartWalker(const WrenchChart& chart)
    : chart_(chart), point_(chart.make_point()), trial_(chart.make_point()),
      length_(chart.manipulator()->characteristic_length) {}

bool ChartWalker::project(ChartWrenches* z, int max_iterations, double tolerance, const Eigen::Vector3d& offsets) {
  const ChartWrenches& s = chart_.wrench_scale();
  if (!chart_.shoot(*z, true, &point_)) return false;
  double norm = (point_.offsets - offsets).norm() / length_;
  for (int it = 0; it < max_iterations && norm > tolerance; ++it) {
    const Eigen::Matrix<double, 3, 6> A = point_.J_offsets_z * s.asDiagonal() / length_;
    Vector6d dw = -A.transpose() * (A * A.transpose()).partialPivLu().solve((point_.offsets - offsets) / length_);
    if (!dw.allFinite()) return false;
    const double size = dw.lpNorm<Eigen::Infinity>();
    if (size > kMaxScaledStep) dw *= kMaxScaledStep / size;
    // Backtracking on the offsets; each trial is shot with its Jacobians
    // (they cost little more than the shot), so an accepted one is ready.
    bool accepted = false;
    double t = 1.0;
    for (int k = 0; k < 5 && !accepted; ++k, t *= 0.5) {
      const ChartWrenches zt = *z + t * s.cwiseProduct(dw);
      if (chart_.shoot(zt, true, &trial_) && (trial_.offsets - offsets).norm() / length_ < norm) {
        *z = zt;
        std::swap(point_, trial_);
        accepted = true;
      }
    }
    if (!accepted) return false;
    norm = (point_.offsets - offsets).norm() / length_;
  }
  return norm <= tolerance;
}

Eigen::Matrix<double, 6, 3> ChartWalker::tangent_basis() const {
  // The null space of the scaled offset Jacobian A (3 x 6): the last three
  // columns of Q in A^T = Q R.
  const Eigen::Matrix<double, 6, 3> At = (point_.J_offsets_z * chart_.wrench_scale().asDiagonal()).transpose();
  Eigen::HouseholderQR<Eigen::Matrix<double, 6, 3>> qr(At);
  const Eigen::Matrix<double, 6, 6> Q = qr.householderQ();
  return Q.rightCols<3>();
}

Eigen::Matrix<double, 6, 6> ChartWalker::input_jacobian() const {
  const ChartWrenches& s = chart_.wrench_scale();
  Eigen::Matrix<double, 6, 6> J_u;
  for (int j = 0; j < 3; ++j) {
    J_u.row(2 * j) = point_.J_along_z.row(j) * s.asDiagonal() / length_;
    J_u.row(2 * j + 1) = point_.J_psi_z.row(j) * s.asDiagonal();
  }
  return J_u;
}

Eigen::Matrix<double, 6, 3> ChartWalker::input_directions() const {
  Eigen::HouseholderQR<Eigen::Matrix<double, 6, 3>> qr(input_jacobian() * tangent_basis());
  const Eigen::Matrix<double, 6, 6> Q = qr.householderQ();
  return Q.leftCols<3>();
}

bool ChartWalker::move_inputs(ChartWrenches* z, const Eigen::Matrix<double, 6, 1>& du, double tolerance,
                              int max_steps) {
  const ChartWrenches& s = chart_.wrench_scale();
  const auto metric = [&](const Inputs& u) { return scaled_inputs(u, length_); };
  if (!project(z)) return false;
  const Eigen::Matrix<double, 6, 1> target = metric(point_.inputs) + du;
  for (int step = 0; step < max_steps; ++step) {
    const Eigen::Matrix<double, 6, 1> remaining = target - metric(point_.inputs);
    if (remaining.lpNorm<Eigen::Infinity>() <= tolerance) return project(z);  // tight at the end
    const Eigen::Matrix<double, 6, 3> T = tangent_basis();
    const Eigen::Matrix<double, 6, 3> JT = input_jacobian() * T;
    Eigen::Vector3d a = JT.colPivHouseholderQr().solve(remaining);
    if (!a.allFinite()) return false;
    // The target is off this sheet (the rest is normal to its input image)
    // and the steps have come to a stop: no further step reaches it.
    if ((JT * a).lpNorm<Eigen::Infinity>() <= 0.1 * tolerance) return false;
    Eigen::Matrix<double, 6, 1> dw = T * a;
    const double size = dw.lpNorm<Eigen::Infinity>();
    if (size > kMaxScaledStep) dw *= kMaxScaledStep / size;
    bool moved = false;
    for (int half = 0; half < 3 && !moved; ++half, dw *= 0.5) {
      ChartWrenches zt = *z + s.cwiseProduct(dw);
      if (project(&zt, 10, kIntermediateTolerance)) {
        *z = zt;
        moved = true;
      }
    }
    if (!moved) {
      project(z);  // back at z
      return false;
    }
  }
  return (target - metric(point_.inputs)).lpNorm<Eigen::Infinity>() <= tolerance && project(z);
}

}  // namespace ppcm::drive_detail
