// Newton on any square Residual with its dense Jacobian, solved after
// equilibration by LU where regular, else by the minimum-norm least-squares
// step. O(N^3) per iteration: the reference.
#pragma once

#include <memory>

#include <Eigen/Core>

#include "ppcm/problems/residual.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm {

class DenseNewtonSystem final : public NewtonSystem {
 public:
  DenseNewtonSystem(Residual& residual, double singular_rcond);
  ~DenseNewtonSystem() override;
  int num_unknowns() const override { return residual_.num_unknowns(); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) override { return residual_.evaluate(x, r, nullptr); }
  bool step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) override;

 private:
  Residual& residual_;
  double singular_rcond_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd scratch_;
  struct Solver;
  std::unique_ptr<Solver> solver_;
};

}  // namespace ppcm
