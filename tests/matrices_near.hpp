// The comparison every derivative test uses: |a - b| <= atol + rtol |b|
// entrywise; on failure it names the worst entry (and catches NaN).
#pragma once

#include <cmath>
#include <sstream>

#include <Eigen/Core>
#include <gtest/gtest.h>

namespace ppcm::testing_support {

inline ::testing::AssertionResult matrices_near(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& reference,
                                                double atol, double rtol = 0.0) {
  if (analytic.rows() != reference.rows() || analytic.cols() != reference.cols())
    return ::testing::AssertionFailure() << "size " << analytic.rows() << "x" << analytic.cols() << " vs "
                                         << reference.rows() << "x" << reference.cols();
  double worst = 0.0;
  int wi = 0, wj = 0;
  for (int i = 0; i < analytic.rows(); ++i)
    for (int j = 0; j < analytic.cols(); ++j) {
      const double error = std::abs(analytic(i, j) - reference(i, j));
      const double excess = error == 0.0 ? 0.0 : error / (atol + rtol * std::abs(reference(i, j)));
      if (!(excess <= worst)) {  // also catches NaN
        worst = excess;
        wi = i;
        wj = j;
      }
    }
  if (worst <= 1.0) return ::testing::AssertionSuccess();
  std::ostringstream s;
  s.precision(12);
  s << "entry (" << wi << ", " << wj << "): analytic " << analytic(wi, wj) << ", reference " << reference(wi, wj)
    << " (error " << std::abs(analytic(wi, wj) - reference(wi, wj)) << ", " << worst << " x tolerance)";
  return ::testing::AssertionFailure() << s.str();
}

}  // namespace ppcm::testing_support
