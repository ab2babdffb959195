// A single strip as a cantilever under a dead tip load against the public
// table (docs/model.md §15), and the O(1/n^2) convergence of the discretisation.
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "ppcm/problems/cantilever.hpp"
#include "ppcm/solvers/dense_newton_system.hpp"

namespace ppcm {
namespace {

// Tip response (v/L, u/L, tip angle) at n segments, ramping the load in ten
// steps (at alpha = 10 the straight start is far from the answer).
Eigen::Vector3d solve_cantilever(int n, double alpha) {
  const StripProperties strip;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  NewtonOptions opt;
  opt.residual_tolerance = 1e-13;
  for (int k = 1; k <= 10; ++k) {
    CantileverProblem step(strip, n, alpha * k / 10.0);
    DenseNewtonSystem system(step, opt.singular_rcond);
    const SolveReport rep = newton_solve(system, opt, &x);
    EXPECT_TRUE(rep.converged()) << rep.message;
  }
  CantileverProblem p(strip, n, alpha);
  return p.tip_response(x);
}

TEST(Cantilever, MatchesTheTableWithinTheDiscretisationError) {
  for (const CantileverReference& ref : cantilever_table()) {
    const Eigen::Vector3d coarse = solve_cantilever(40, ref.alpha);
    const Eigen::Vector3d fine = solve_cantilever(80, ref.alpha);
    // With e(n) = C/n^2, e(80) = (v40 - v80)/3. Allow 50 % for the higher
    // order terms, plus 5e-6 for the table's rounding to 5 digits.
    auto bound = [&](int i) { return 1.5 * std::abs(coarse(i) - fine(i)) / 3.0 + 5e-6; };
    EXPECT_NEAR(fine(0), ref.deflection, bound(0)) << "alpha " << ref.alpha;
    EXPECT_NEAR(fine(1), ref.shortening, bound(1)) << "alpha " << ref.alpha;
    if (ref.tip_angle) {
      EXPECT_NEAR(fine(2), *ref.tip_angle, bound(2)) << "alpha " << ref.alpha;
    }
    // Richardson's extrapolation removes the 1/n^2 term: within the rounding
    // of the table and a small 1/n^4 remainder.
    const Eigen::Vector3d extrapolated = (4.0 * fine - coarse) / 3.0;
    EXPECT_NEAR(extrapolated(0), ref.deflection, 2e-5) << "alpha " << ref.alpha;
    EXPECT_NEAR(extrapolated(1), ref.shortening, 2e-5) << "alpha " << ref.alpha;
    if (ref.tip_angle) {
      EXPECT_NEAR(extrapolated(2), *ref.tip_angle, 2e-5) << "alpha " << ref.alpha;
    }
  }
}

TEST(Cantilever, DiscretisationConvergesWithOrderTwo) {
  for (double alpha : {1.0, 5.0}) {
    std::map<int, Eigen::Vector3d> v;
    for (int n : {10, 20, 40, 80}) v[n] = solve_cantilever(n, alpha);
    for (int i = 0; i < 3; ++i) {
      // Order from successive differences: log2(|v10 - v20| / |v20 - v40|).
      const double p1 = std::log2(std::abs(v[10](i) - v[20](i)) / std::abs(v[20](i) - v[40](i)));
      const double p2 = std::log2(std::abs(v[20](i) - v[40](i)) / std::abs(v[40](i) - v[80](i)));
      EXPECT_NEAR(p1, 2.0, 0.15) << "alpha " << alpha << " component " << i;
      EXPECT_NEAR(p2, 2.0, 0.1) << "alpha " << alpha << " component " << i;
    }
  }
}

}  // namespace
}  // namespace ppcm
