// Points of the energy form for the structured-against-dense tests: the
// default model's straight pose with the joints bent by smooth profiles,
// and tip wrenches of a few newtons. The structured formulas hold at any
// (x, lambda), not only at equilibria. And the dense reference for the
// reduced Hessian Z^T H Z at such a point.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {

struct BentPoint {
  Eigen::VectorXd x;
  Eigen::Matrix<double, 9, 1> lambda;
};
inline BentPoint bent_point(const EnergyEquilibrium& e, double amplitude, double force, int seed) {
  const int np = e.layout().np;
  const bool axial = e.model().discretization.axial_compliance;
  BentPoint b;
  b.x = Eigen::VectorXd::Zero(e.layout().size());
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < np; ++i) {
      const double s = (i + 0.5) / np;
      const bool stretch = axial && i % 2 == 1;
      b.x(j * np + i) = (stretch ? 1e-6 : amplitude / np * 20.0 / (axial ? 2 : 1)) *
                        std::sin(3.0 * s + seed + j) * (1 + 0.3 * std::cos(5 * s * (j + 1)));
    }
  b.x.tail<3>() << 0.01 * seed, 0.25, 0.05;
  for (int k = 0; k < 9; ++k) b.lambda(k) = force * std::sin(1.3 * k + seed) * (k % 3 == 2 ? 0.05 : 1.0);
  return b;
}

struct DenseReduced {
  Eigen::MatrixXd A, Z, H_reduced, modes;
  Eigen::VectorXd eigenvalues;  // ascending
};

inline DenseReduced dense_reduced(const EnergyEquilibrium& e, const Eigen::VectorXd& x, const Multipliers& lambda) {
  DenseReduced out;
  EnergyData d = e.make_data();
  e.evaluate_constraints(x, nullptr, d);
  e.constraint_jacobian(d, &out.A);
  Eigen::MatrixXd H;
  e.lagrangian_hessian(x, lambda, 1.0, d, &H);
  // Parallel straight strips make the closure rows dependent: the SVD's
  // rank, not 9, decides the null space.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(out.A, Eigen::ComputeFullV);
  svd.setThreshold(1e-10);
  const int N = static_cast<int>(x.size()), rank = static_cast<int>(svd.rank());
  out.Z = svd.matrixV().rightCols(N - rank);
  out.H_reduced = out.Z.transpose() * H * out.Z;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (out.H_reduced + out.H_reduced.transpose()));
  out.eigenvalues = eig.eigenvalues();
  out.modes = out.Z * eig.eigenvectors();
  return out;
}

}  // namespace ppcm
