// The workspace experiment in its small configuration (3 x 3 positions, 13
// phis, n = 10): its physics claims, an independent check of a reported
// extreme, sharding and determinism.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include <gtest/gtest.h>

#include "experiments.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"

using namespace ppcm;
using namespace ppcm::experiments;

namespace {

ExperimentConfig quick_config(int jobs, int shard_index = 0, int shard_count = 1) {
  static Progress silent(nullptr, false);
  ExperimentConfig c;
  c.model = default_model();
  c.model.discretization.segments = 10;
  c.out = std::filesystem::temp_directory_path() / "ppcm_test_workspace";
  c.quick = true;
  c.jobs = jobs;
  c.shard_index = shard_index;
  c.shard_count = shard_count;
  c.progress = &silent;
  return c;
}

// The unsharded run with two threads, computed once for the suite.
const ExperimentOutcome& reference() {
  static const ExperimentOutcome o = run_workspace(quick_config(2));
  return o;
}

const CsvTable& table_named(const ExperimentOutcome& o, const std::string& name) {
  for (const CsvTable& t : o.tables)
    if (t.name() == name) return t;
  throw std::runtime_error("no table " + name);
}

std::string text(const CsvCell& c) { return std::get<std::string>(c); }
long long integer(const CsvCell& c) { return std::get<long long>(c); }

// Cells compared exactly: every position is computed by the same code from
// the same seeds whatever the thread or shard, so the doubles are bitwise
// equal (NaN, an empty range, compares equal to NaN here).
bool same_cell(const CsvCell& a, const CsvCell& b) {
  if (a.index() != b.index()) return false;
  if (const double* x = std::get_if<double>(&a)) {
    const double y = std::get<double>(b);
    return (std::isnan(*x) && std::isnan(y)) || *x == y;
  }
  return a == b;
}

void expect_same_rows(const std::vector<std::vector<CsvCell>>& a, const std::vector<std::vector<CsvCell>>& b,
                      const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), b[i].size()) << what;
    for (std::size_t c = 0; c < a[i].size(); ++c) EXPECT_TRUE(same_cell(a[i][c], b[i][c])) << what << " row " << i << " col " << c;
  }
}

std::vector<std::vector<CsvCell>> rows_of(const CsvTable& t) {
  std::vector<std::vector<CsvCell>> r;
  for (std::size_t i = 0; i < t.rows(); ++i) r.push_back(t.row(i));
  return r;
}

}  // namespace

TEST(WorkspaceExperiment, UnionIsAtLeastTheBestSingleOrderAtEveryPosition) {
  const ExperimentOutcome& o = reference();
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& t = table_named(o, "workspace");
  std::map<long long, double> best, uni;
  std::map<long long, int> orders;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const long long p = integer(t.at(i, "point"));
    const double m = t.number(i, "measure_rad");
    if (text(t.at(i, "order")) == "union") {
      uni[p] = m;
    } else {
      best[p] = std::max(best[p], m);
      ++orders[p];
    }
  }
  ASSERT_EQ(uni.size(), 9u);  // the quick grid: 3 x 3 positions
  double union_sum = 0.0, best_sum = 0.0;
  for (const auto& [p, m] : uni) {
    EXPECT_EQ(orders[p], 6) << "position " << p;
    // Measures are counts of grid phis times one spacing: exact comparison.
    EXPECT_GE(m, best[p]) << "position " << p;
    union_sum += m;
    best_sum += best[p];
  }
  EXPECT_GT(best_sum, 0.0) << "some order reaches some pose";
  EXPECT_GE(union_sum, best_sum);
  // Per pose: the union is reached exactly where some order is.
  const CsvTable& poses = table_named(o, "workspace_poses");
  std::map<std::pair<long long, double>, int> any;
  for (std::size_t i = 0; i < poses.rows(); ++i)
    any[{integer(poses.at(i, "point")), poses.number(i, "phi_rad")}] |= int(integer(poses.at(i, "reached")));
  std::map<long long, int> count;
  for (const auto& [key, r] : any) count[key.first] += r;
  const double dphi = o.summary["grid"]["dphi_rad"].get<double>();
  for (const auto& [p, m] : uni) EXPECT_DOUBLE_EQ(m, count[p] * dphi) << "position " << p;
  ASSERT_GE(o.claims.size(), 1u);
  EXPECT_TRUE(o.claims[0].holds) << o.claims[0].numbers;
}

// The extreme phi_max of the order with the widest range at the centre,
// checked without the experiment's machinery: a forward solve at the inputs
// it reports, and a fresh, larger redundancy sampling one grid step beyond.
TEST(WorkspaceExperiment, ReportedExtremeIsAStableEquilibriumAndNothingBeyondIt) {
  const ExperimentOutcome& o = reference();
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& t = table_named(o, "workspace");
  const long long centre = 4;  // the middle of the 3 x 3 grid
  std::string order;
  double widest = -1.0;
  for (std::size_t i = 0; i < t.rows(); ++i)
    if (integer(t.at(i, "point")) == centre && text(t.at(i, "order")) != "union" &&
        t.number(i, "measure_rad") > widest) {
      widest = t.number(i, "measure_rad");
      order = text(t.at(i, "order"));
    }
  ASSERT_GT(widest, 0.0) << "some order reaches the centre";
  const CsvTable& ex = table_named(o, "workspace_extremes");
  std::optional<std::size_t> row;
  for (std::size_t i = 0; i < ex.rows(); ++i)
    if (integer(ex.at(i, "point")) == centre && text(ex.at(i, "order")) == order && text(ex.at(i, "end")) == "max")
      row = i;
  ASSERT_TRUE(row);
  const Pose pose(ex.number(*row, "x_m"), ex.number(*row, "y_m"), ex.number(*row, "phi_rad"));
  Inputs u;
  u << ex.number(*row, "q1_m"), ex.number(*row, "psi1_rad"), ex.number(*row, "q2_m"), ex.number(*row, "psi2_rad"),
      ex.number(*row, "q3_m"), ex.number(*row, "psi3_rad");
  const ExperimentConfig config = quick_config(1);
  EXPECT_TRUE(inputs_within_limits(config.model, u));
  EXPECT_EQ(limb_order(u), order);
  ForwardSolveOptions fo;
  fo.guess_pose = pose;
  const ForwardResult f = solve_forward(config.model, u, Wrench::Zero(), fo);
  ASSERT_TRUE(f.report.converged()) << f.report.message;
  EXPECT_TRUE(f.analysis.stable);
  ASSERT_TRUE(f.shape);
  // The Newton solve converges to ~1e-12 m; 1e-8 leaves room for the
  // conditioning of bent strips and still tells this equilibrium from another.
  EXPECT_LT((f.shape->pose - pose).lpNorm<Eigen::Infinity>(), 1e-8) << f.shape->pose.transpose();

  // One grid step beyond (if the grid goes on): a sampling with twice the
  // experiment's random seeds and another random sequence finds no stable
  // equilibrium of this order either.
  const auto& phis = o.summary["grid"]["phi_rad"];
  const double beyond = pose(2) + o.summary["grid"]["dphi_rad"].get<double>();
  if (beyond > phis.back().get<double>() + 1e-12) GTEST_SKIP() << "phi_max is the end of the scan";
  const Pose next(pose(0), pose(1), beyond);
  const auto manipulator = make_manipulator(config.model);
  RedundancySamplingOptions so;
  so.random_seeds = 96;
  so.stressed_seeds = 0;
  so.seed = 7;
  const RedundancySampling s = sample_redundancy(manipulator, next, Wrench::Zero(), so);
  const InverseEquilibrium problem(manipulator, next, Wrench::Zero());
  int stable = 0, of_order = 0;
  for (const RedundancySample& r : s.samples) {
    const Inputs v = r.y.head<6>();
    if (!inputs_within_limits(config.model, v) || limb_order(v) != order) continue;
    ++of_order;
    if (r.stiffness && analyze_inverse_point(problem, r.y).stable) ++stable;
  }
  EXPECT_EQ(stable, 0) << of_order << " samples of order " << order << " at phi = " << beyond;
}

TEST(WorkspaceExperiment, TwoShardsTogetherGiveTheUnshardedTables) {
  const ExperimentOutcome& whole = reference();
  const ExperimentOutcome s0 = run_workspace(quick_config(2, 0, 2));
  const ExperimentOutcome s1 = run_workspace(quick_config(2, 1, 2));
  ASSERT_TRUE(s0.ran && s1.ran);
  for (const std::string name : {"workspace", "workspace_poses", "workspace_extremes"}) {
    std::vector<std::vector<CsvCell>> merged = rows_of(table_named(s0, name));
    for (auto& r : rows_of(table_named(s1, name))) merged.push_back(r);
    // Merge by the point index, keeping each shard's row order (sort -s).
    std::stable_sort(merged.begin(), merged.end(),
                     [](const auto& a, const auto& b) { return integer(a[0]) < integer(b[0]); });
    expect_same_rows(merged, rows_of(table_named(whole, name)), name);
  }
}

TEST(WorkspaceExperiment, OneThreadAndTwoThreadsGiveTheSameTables) {
  const ExperimentOutcome& two = reference();
  const ExperimentOutcome one = run_workspace(quick_config(1));
  ASSERT_EQ(one.tables.size(), two.tables.size());
  for (std::size_t k = 0; k < one.tables.size(); ++k)
    expect_same_rows(rows_of(one.tables[k]), rows_of(two.tables[k]), one.tables[k].name());
}
