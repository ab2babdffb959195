// The interface a square or least-squares backend sees: residual r(x) and
// its dense Jacobian, Ceres-style. A null jacobian means "not needed"; false
// means "cannot evaluate here" (the backend then backs off).
#pragma once

#include <Eigen/Core>

namespace ppcm {

class Residual {
 public:
  virtual ~Residual() = default;
  virtual int num_unknowns() const = 0;
  virtual int num_residuals() const = 0;
  virtual bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* residual, Eigen::MatrixXd* jacobian) = 0;
};

}  // namespace ppcm
