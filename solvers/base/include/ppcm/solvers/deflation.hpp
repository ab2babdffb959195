// Deflation (Farrell, Birkisson & Funke, SIAM J. Sci. Comput. 2015): to find
// further roots of r after x_1..x_k, solve
//   r~(x) = M(x) r(x),   M(x) = prod_i (1 / |x - x_i|_W^p + shift),
// whose roots are those of r except x_1..x_k (M blows up there, so they are
// no roots of r~). |v|_W^2 = sum_c W_c v_c^2 measures only the components
// with W_c > 0 (e.g. the joint angles: the strips' shapes tell equilibria
// apart). Newton's step for r~ is the step d for r, rescaled:
//   J~ = M J + r grad(M)^T  =>  d~ = d / (1 - grad(log M)^T d),
// so any Newton system deflates without a new factorisation.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "ppcm/solvers/newton.hpp"

namespace ppcm {

struct Deflation {
  std::vector<Eigen::VectorXd> roots;
  Eigen::VectorXd weights;  // per unknown; 0 leaves a component out of the distance
  double power = 2.0;
  double shift = 1.0;       // M -> 1 far from every root, so |r~| -> |r|

  // M(x), and grad log M at x if grad_log is not null.
  double factor(const Eigen::VectorXd& x, Eigen::VectorXd* grad_log) const;
};

// A Newton system for r~ = M r, over any Newton system for r.
class DeflatedSystem final : public NewtonSystem {
 public:
  DeflatedSystem(NewtonSystem& inner, const Deflation& deflation) : inner_(inner), deflation_(deflation) {}
  int num_unknowns() const override { return inner_.num_unknowns(); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) override;
  bool step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) override;

 private:
  NewtonSystem& inner_;
  const Deflation& deflation_;
  Eigen::VectorXd r_, grad_log_;
};

}  // namespace ppcm
