// The load-deflection experiment in its small configuration (n = 10): the
// three redundancy sets under 0-6 N along +x and -y, by continuation. The
// paper's ordering (set 1 stiff both ways, set 3 stiff along y and soft
// along x, set 2 soft both ways), the curves' small-load slope against the
// zero-load compliance, and their monotonicity on stable branches.
#include <cmath>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "experiment_config.hpp"

#include "experiments.hpp"
#include "ppcm/core/model.hpp"

namespace {

using namespace ppcm;
using namespace ppcm::experiments;

std::string text(const CsvTable& t, std::size_t r, const std::string& column) {
  return std::get<std::string>(t.at(r, column));
}

TEST(LoadDeflectionExperiment, ReproducesTheOrderingAndTheZeroLoadCompliance) {
  Progress silent(nullptr, false);
  ExperimentConfig config = quick_config("load_deflection");
  config.progress = &silent;
  const ExperimentOutcome o = run_load_deflection(config);
  ASSERT_TRUE(o.ran) << o.message;
  ASSERT_EQ(o.tables.size(), 2u);
  const CsvTable& steps = o.tables[0];
  const CsvTable& fine = o.tables[1];
  ASSERT_EQ(steps.rows(), 3u * 2u * 7u);  // sets x directions x 0..6 N

  // d[{set, direction}][force]: displacement along the force [m];
  // snapped[force]: some curve has snapped by then.
  std::map<std::pair<int, std::string>, std::map<int, double>> d;
  std::map<std::pair<int, std::string>, double> compliance;
  std::map<int, bool> snapped;
  for (std::size_t r = 0; r < steps.rows(); ++r) {
    const auto key = std::make_pair(int(steps.number(r, "set_index")), text(steps, r, "direction"));
    const int f = int(std::lround(steps.number(r, "force_N")));
    d[key][f] = steps.number(r, "displacement_m");
    if (f == 1) compliance[key] = steps.number(r, "linear_displacement_m");  // C_ff * 1 N
    if (steps.number(r, "branch") > 0) snapped[f] = true;
    // A snap is reported where it happens: the newton whose branch count
    // grew names it in its event.
    if (f > 0 && steps.number(r, "branch") > steps.number(r - 1, "branch")) {
      EXPECT_NE(text(steps, r, "event").find("snap"), std::string::npos) << "row " << r;
    }
    EXPECT_EQ(steps.number(r, "stable"), 1.0) << "set " << key.first << " " << key.second << " at " << f << " N";
  }
  ASSERT_EQ(d.size(), 6u);
  ASSERT_EQ((d[{1, "+x"}][0]), 0.0);

  // The paper's ordering, at every whole newton up to the first snap
  // (displacements differ by factors, not by the continuation's 1e-10
  // accuracy: strict compares). What does not hold at n = 10: set 3 along
  // -y buckles and snaps at 4.35 N (at n = 20 it carries 6 N, 6.8 mm), so
  // from 5 N set 3 and set 2 swap along -y; the experiment's claims say so.
  // Which of sets 1 and 3 (both stiff along y) is the stiffer along y is
  // not a claim (n = 10: set 3 at 1-3 N; n = 20: set 1).
  int compared = 0;
  for (int f = 1; f <= 6 && !snapped[f]; ++f, ++compared) {
    SCOPED_TRACE("force " + std::to_string(f) + " N");
    const auto x = [&](int s) { return d[{s, "+x"}][f]; };
    const auto y = [&](int s) { return d[{s, "-y"}][f]; };
    // Set 1 stiff both ways.
    EXPECT_LT(x(1), x(2));
    EXPECT_LT(x(1), x(3));
    EXPECT_LT(y(1), y(2));
    // Set 3 stiff along y, soft along x.
    EXPECT_LT(y(3), y(2));
    EXPECT_GT(x(3), x(1));
    EXPECT_GT(x(3), y(3));
    // Set 2 soft both ways.
    EXPECT_GT(x(2), x(1));
    EXPECT_GT(y(2), y(1));
  }
  EXPECT_GE(compared, 4);  // the ordering is tested over most of the range, not vacuously
  // Set 1's claim involves no curve that snaps here: it holds at every load;
  // and the small-load check (below) is the experiment's own claim too.
  for (const Claim& c : o.claims) {
    if (c.statement.rfind("set 1", 0) == 0 || c.statement.rfind("the small-load", 0) == 0) {
      EXPECT_TRUE(c.holds) << c.statement << ": " << c.numbers;
    }
  }

  // Independent check: the continuation's first point (at about 0.02 N)
  // against the analysis's compliance at zero load. The secant slope there
  // differs from the tangent by (curvature / slope) * F / 2: the curves bend
  // by at most a few % per newton here, i.e. under 0.1 % at 0.02 N; and the
  // path's corrector (1e-10 residual) is far below. 1 % leaves a wide margin
  // and still catches a wrong compliance, load sign or direction.
  std::map<std::pair<int, std::string>, bool> seen;
  for (std::size_t r = 0; r < fine.rows(); ++r) {
    const auto key = std::make_pair(int(fine.number(r, "set_index")), text(fine, r, "direction"));
    const double force = fine.number(r, "force_N");
    if (force <= 0 || seen[key]) continue;
    seen[key] = true;
    EXPECT_LT(force, 0.05) << "set " << key.first << " " << key.second;
    EXPECT_NEAR(fine.number(r, "displacement_m") / force / compliance[key], 1.0, 0.01)
        << "set " << key.first << " " << key.second;
  }
  EXPECT_EQ(seen.size(), 6u);

  // On a stable branch the tangent compliance is positive definite, so the
  // displacement along the force grows with the force (to the corrector's
  // accuracy, far below 1e-9 m); snaps (a new branch) may jump.
  for (std::size_t r = 1; r < fine.rows(); ++r) {
    if (fine.number(r, "set_index") != fine.number(r - 1, "set_index") ||
        text(fine, r, "direction") != text(fine, r - 1, "direction") ||
        fine.number(r, "branch") != fine.number(r - 1, "branch") || fine.number(r, "stable") != 1.0 ||
        fine.number(r - 1, "stable") != 1.0)
      continue;
    EXPECT_GE(fine.number(r, "force_N"), fine.number(r - 1, "force_N") - 1e-12) << "row " << r;
    EXPECT_GE(fine.number(r, "displacement_m"), fine.number(r - 1, "displacement_m") - 1e-9) << "row " << r;
  }
}

}  // namespace
