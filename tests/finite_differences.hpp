// The derivative tests' common tools: central differences of any vector
// function, and the entrywise comparison every derivative test uses.
#pragma once

#include <Eigen/Core>

#include "matrices_near.hpp"

namespace ppcm::testing_support {

// Column k: (f(x + h e_k) - f(x - h e_k)) / 2h, error O(h^2) + round-off
// O(eps |f| / h).
template <class F>
Eigen::MatrixXd central_difference(const F& f, const Eigen::VectorXd& x, double h) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd D(f0.size(), x.size());
  for (int k = 0; k < x.size(); ++k) {
    Eigen::VectorXd xp = x, xm = x;
    xp(k) += h;
    xm(k) -= h;
    D.col(k) = (f(xp) - f(xm)) / (2 * h);
  }
  return D;
}

}  // namespace ppcm::testing_support
