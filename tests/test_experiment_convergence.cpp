// The convergence experiment in its small configuration (n = 5..80): the
// order of the discretisation, and the errors at n = 20 against the
// published cantilever table (docs/model.md §15).
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "experiment_config.hpp"

#include "experiments.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/problems/cantilever.hpp"

namespace {

using namespace ppcm;
using namespace ppcm::experiments;

TEST(ConvergenceExperiment, OrderTwoAndTheTableAtTwentySegments) {
  Progress silent(nullptr, false);
  ExperimentConfig config = quick_config("convergence");
  config.progress = &silent;
  const ExperimentOutcome o = run_convergence(config);
  ASSERT_TRUE(o.ran) << o.message;
  ASSERT_EQ(o.tables.size(), 2u);
  const CsvTable& errors = o.tables[0];
  const CsvTable& orders = o.tables[1];
  EXPECT_EQ(errors.rows(), 4u * 5u);  // 4 alphas x n = 5, 10, 20, 40, 80
  EXPECT_EQ(orders.rows(), 4u * 3u);  // 4 alphas x (deflection, shortening, tip angle)
  const double L = default_model().strips[0].length;

  // The order: the method is second order (docs/model.md §3). Fitted over
  // n = 20, 40 against Romberg's extrapolation of 20, 40, 80, and from the
  // successive differences of 20, 40, 80: 2 +- 0.1, the band
  // tests/test_cantilever.cpp allows at these n (higher-order terms).
  for (std::size_t r = 0; r < orders.rows(); ++r) {
    EXPECT_NEAR(orders.number(r, "order_ref"), 2.0, 0.1) << "row " << r;
    EXPECT_NEAR(orders.number(r, "order_successive"), 2.0, 0.1) << "row " << r;
  }

  // At n = 20 against the published table. The table is rounded to 5
  // decimals (5e-6 of L or rad) and the extrapolated reference is within
  // ~1e-6 of the exact answer at n = 80 (its remainder is O(1/n^6)), so the
  // error against the table and against the reference must agree to 1e-5
  // (in L or rad); the error itself, the O(1/n^2) term, is below 1e-3 of L
  // (0.25 mm) or 1e-3 rad: at most 0.99e-3 (alpha = 10), so n = 20 is fine.
  int tabulated = 0;
  for (std::size_t r = 0; r < orders.rows(); ++r) {
    const double published = orders.number(r, "published");
    if (std::isnan(published)) continue;
    ++tabulated;
    const std::string unit = std::get<std::string>(orders.at(r, "unit"));
    const double scale = unit == "m" ? L : 1.0;
    const double e_table = orders.number(r, "error_n20_table") / scale;
    const double e_ref = orders.number(r, "error_n20_ref") / scale;
    EXPECT_NEAR(e_table, e_ref, 1e-5) << "row " << r;
    EXPECT_LE(std::abs(e_table), 1e-3) << "row " << r;
    // The extrapolation reproduces the table within 2e-5 (the bound of
    // tests/test_cantilever.cpp: the rounding and a small remainder).
    EXPECT_NEAR(orders.number(r, "reference") / scale, published / scale, 2e-5) << "row " << r;
  }
  EXPECT_EQ(tabulated, 10);  // v and u at four alphas, the tip angle at two

  // The errors fall as 1/n^2: halving the segment length quarters the error
  // against the reference (within 10 %: the 1/n^4 term at n = 20).
  for (std::size_t r = 0; r + 1 < errors.rows(); ++r) {
    if (errors.number(r, "segments") != 20) continue;
    ASSERT_EQ(errors.number(r + 1, "segments"), 40);
    const double ratio = errors.number(r, "deflection_error_ref_m") / errors.number(r + 1, "deflection_error_ref_m");
    EXPECT_NEAR(ratio, 4.0, 0.4) << "alpha " << errors.number(r, "alpha");
  }
  for (const Claim& c : o.claims) EXPECT_TRUE(c.holds) << c.statement << ": " << c.numbers;
}

}  // namespace
