// Newton on any Residual with its dense Jacobian: LU where it is regular,
// the minimum-norm least-squares step (complete orthogonal decomposition)
// where it is singular. O(N^3) per iteration: the reference.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>

#include "ppcm/problems/residual.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm {

class DenseNewtonSystem final : public NewtonSystem {
 public:
  DenseNewtonSystem(Residual& residual, double singular_rcond)
      : residual_(residual), singular_rcond_(singular_rcond) {}
  int num_unknowns() const override { return residual_.num_unknowns(); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) override { return residual_.evaluate(x, r, nullptr); }
  bool step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) override;

 private:
  Residual& residual_;
  double singular_rcond_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd scratch_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod_;
};

}  // namespace ppcm
