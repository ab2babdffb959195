// The workspace experiment: over a grid of platform positions (x, y), the
// orientations phi that a stable equilibrium within the input limits reaches
// at zero load, per limb order (docs/model.md §11) and for their union (a
// manipulator whose drives may pass each other).
//
// Method (a decision per pose, not a continuation that could stop early):
// - At every grid position the phi grid is scanned outwards from phi = 0
//   (up, then down), each pose warm-started from its neighbour in phi.
// - Warm step: the stable points of each order found at the neighbouring phi
//   are projected onto this pose's solution set (sample_redundancy without
//   walk or random seeds). An order whose projection is a stable equilibrium
//   within the limits reaches the pose: a positive decision is always an
//   exact stable equilibrium, and in the interior it costs a few projections.
// - Only if some order is still open, the whole redundancy is sampled
//   (wrench-space seeds walked over the solution set across working modes
//   and limb orders, step 0.6, 64 random seeds, the neighbour's points as
//   extra seeds). An order none of whose samples is stable is "not reached":
//   a negative decision relies on the sampler's coverage.
// - The samples are grouped by limb order; stability is the dense analysis
//   (analyze_inverse_point). Candidates with a positive definite chart
//   compliance (necessary) are tried nearest first to the neighbour's stable
//   point of that order, so the first analysis usually decides; at most
//   kMaxAnalyses per order and sampling (a bound on the cost; the tables
//   count the poses where it cut a search short).
// - "Range" of an order at (x, y) = the set R of reachable phi on the grid.
//   Reported: its extent [phi_min, phi_max], its measure |R| dphi (each
//   reachable grid phi stands for a cell dphi wide), its coverage |R| / grid
//   size and its number of connected runs. The union's R is the union of the
//   orders' sets, so "union >= best single order" holds by construction on
//   the common grid; what is measured is by how much it is larger. The extent
//   is exact to the grid spacing dphi (the neighbouring grid phi outside it
//   found no stable equilibrium of that order, unless it is the scan's end).
// - Every grid position is independent (no warm start across positions), so
//   the points run in parallel over config.jobs threads (the Newton-type
//   chart walk and analysis are thread-safe; no Ipopt), and the results do not
//   depend on the number of threads or on sharding.
//
// Shards: shard i of N computes the grid positions whose index % N == i. Its
// tables hold the tidy rows of those positions only (column `point`), so the
// whole tables are the shards' CSVs concatenated under one header, e.g.
//   head -1 s0/workspace.csv > all/workspace.csv
//   tail -q -n +2 workspace-shard-*-of-N/workspace.csv | sort -t, -k1,1n -s >> all/workspace.csv
// (the same for workspace_poses.csv and workspace_extremes.csv); copy one
// shard's summary.json beside them (its "results.grid" is the whole grid) and
// run experiments/plots/workspace.py on that directory. The plot script also
// draws a single shard's directory (the missing positions blank).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "experiments.hpp"
#include "parallel.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"

namespace ppcm::experiments {

namespace {

constexpr int kOrders = 6;
const std::array<std::string, kOrders> kOrderNames = {"1-2-3", "1-3-2", "2-1-3", "2-3-1", "3-1-2", "3-2-1"};
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
// Bound on the dense analyses per order and pose (each ~25 chart compliances).
constexpr int kMaxAnalyses = 12;

int order_index(const std::string& order) {
  for (int o = 0; o < kOrders; ++o)
    if (kOrderNames[o] == order) return o;
  return -1;
}

struct Grid {
  std::vector<double> xs, ys, phis;  // [m], [m], [rad]
  double dphi = 0.0;
  long points() const { return long(xs.size() * ys.size()); }
  // Point index p = iy * nx + ix (x fastest).
  double x(long p) const { return xs[p % xs.size()]; }
  double y(long p) const { return ys[p / xs.size()]; }
};

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = n == 1 ? a : a + (b - a) * i / (n - 1);
  return v;
}

// Positions in the default machine's reach below its home height (0.25 m,
// straight strips); the phi grid symmetric about 0 and wide enough that the
// scan's ends are not reached (the tables say if they are).
Grid make_grid(const Model& model, bool quick) {
  const double L = model.strips[0].length;
  Grid g;
  if (quick) {
    g.xs = linspace(-0.16 * L, 0.16 * L, 3);
    g.ys = linspace(0.6 * L, 0.88 * L, 3);
    g.phis = linspace(-150 * kDeg, 150 * kDeg, 13);
  } else {
    g.xs = linspace(-0.24 * L, 0.24 * L, 7);
    g.ys = linspace(0.44 * L, 0.84 * L, 6);
    g.phis = linspace(-150 * kDeg, 150 * kDeg, 31);
  }
  g.dphi = g.phis.size() > 1 ? g.phis[1] - g.phis[0] : 0.0;
  return g;
}

// One order at one pose: reached, and by which equilibrium.
struct OrderAtPose {
  bool reached = false;
  int samples = 0;        // within-limit samples of this order examined (warm and full)
  int analyses = 0;       // dense analyses spent
  bool capped = false;    // kMaxAnalyses cut the search before a decision
  Eigen::VectorXd y;      // the stable equilibrium (inverse unknowns) when reached
  double margin = 0.0;    // its stability margin
};

struct PointResult {
  std::vector<std::array<OrderAtPose, kOrders>> at;  // per phi
  int samplings = 0;       // full (walked) samplings
  int warm_samplings = 0;  // projections of the neighbour's points only
  double time_s = 0.0;
};

PointResult scan_point(const std::shared_ptr<const Manipulator>& manipulator, const Grid& grid, long p,
                       const RedundancySamplingOptions& sampling) {
  const auto t0 = std::chrono::steady_clock::now();
  const Model& model = manipulator->model;
  const double length = manipulator->characteristic_length;
  const int nphi = int(grid.phis.size());
  PointResult out;
  out.at.resize(nphi);
  const Wrench load = Wrench::Zero();

  const auto decide = [&](int k, const std::array<std::optional<Eigen::VectorXd>, kOrders>& previous) {
    const Pose pose(grid.x(p), grid.y(p), grid.phis[k]);
    std::array<OrderAtPose, kOrders>& at = out.at[k];
    if (std::string why; !pose_within_reach(model, pose, &why)) return;  // no equilibrium can exist
    std::vector<Eigen::VectorXd> known;
    for (const auto& y : previous)
      if (y) known.push_back(*y);
    const InverseEquilibrium problem(manipulator, pose, load);
    // Decides the orders still open from the samples of one sampling.
    const auto examine = [&](const RedundancySampling& s) {
      std::array<std::vector<int>, kOrders> candidates;
      for (int i = 0; i < int(s.samples.size()); ++i) {
        const Inputs u = s.samples[i].y.head<6>();
        if (!inputs_within_limits(model, u)) continue;
        const int o = order_index(limb_order(u));
        ++at[o].samples;
        if (!at[o].reached && s.samples[i].stiffness) candidates[o].push_back(i);
      }
      for (int o = 0; o < kOrders; ++o) {
        std::vector<int>& c = candidates[o];
        if (previous[o]) {
          const Inputs u0 = scaled_inputs(previous[o]->head<6>(), length);
          std::vector<double> d(s.samples.size(), 0.0);
          for (int i : c) d[i] = (scaled_inputs(s.samples[i].y.head<6>(), length) - u0).norm();
          std::stable_sort(c.begin(), c.end(), [&](int a, int b) { return d[a] < d[b]; });
        }
        int spent = 0;  // per sampling: the full one gets its own budget
        for (int i : c) {
          if (spent == kMaxAnalyses) {
            at[o].capped = true;
            break;
          }
          ++spent;
          ++at[o].analyses;
          const EquilibriumAnalysis a = analyze_inverse_point(problem, s.samples[i].y);
          if (a.stable) {
            at[o].reached = true;
            at[o].capped = false;
            at[o].y = s.samples[i].y;
            at[o].margin = a.stability_margin;
            break;
          }
        }
      }
    };
    // First the neighbour's stable points alone, projected onto this pose (no
    // walk): an order they confirm is reached (an exact stable equilibrium).
    // Only if some order stays open, the whole redundancy is sampled; so the
    // expensive walk runs where an order may be missing, not in the interior.
    if (!known.empty()) {
      RedundancySamplingOptions warm = sampling;
      warm.walk = false;
      warm.random_seeds = 0;
      warm.stressed_seeds = 0;
      examine(sample_redundancy(manipulator, pose, load, warm, known));
      ++out.warm_samplings;
    }
    bool open = false;
    for (const OrderAtPose& a : at) open |= !a.reached;
    if (open) {
      examine(sample_redundancy(manipulator, pose, load, sampling, known));
      ++out.samplings;
    }
  };
  const auto seeds_of = [&](int k) {
    std::array<std::optional<Eigen::VectorXd>, kOrders> seeds;
    for (int o = 0; o < kOrders; ++o)
      if (out.at[k][o].reached) seeds[o] = out.at[k][o].y;
    return seeds;
  };

  // Outwards from the phi nearest 0: up, then down, each warm from its neighbour.
  int k0 = 0;
  for (int k = 0; k < nphi; ++k)
    if (std::abs(grid.phis[k]) < std::abs(grid.phis[k0])) k0 = k;
  decide(k0, {});
  for (int k = k0 + 1; k < nphi; ++k) decide(k, seeds_of(k - 1));
  for (int k = k0 - 1; k >= 0; --k) decide(k, seeds_of(k + 1));
  out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

// The reachable set of one order (or the union) at one position, on the phi grid.
struct RangeStats {
  int count = 0;
  int runs = 0;
  int first = -1, last = -1;  // grid indices of phi_min, phi_max
};

RangeStats stats_of(const std::vector<char>& reached) {
  RangeStats r;
  for (int k = 0; k < int(reached.size()); ++k) {
    if (!reached[k]) continue;
    ++r.count;
    if (r.first < 0) r.first = k;
    r.last = k;
    if (k == 0 || !reached[k - 1]) ++r.runs;
  }
  return r;
}

std::string fmt(double v, int digits = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

ExperimentOutcome run_workspace(const ExperimentConfig& config) {
  ExperimentOutcome out;
  const Model& model = config.model;
  const Grid grid = make_grid(model, config.quick);
  const auto manipulator = make_manipulator(model);
  RedundancySamplingOptions sampling;
  sampling.random_seeds = 64;
  sampling.stressed_seeds = 0;  // the orders are found without them (and the recorded maps were made so)

  const int shard_count = std::max(1, config.shard_count);
  const int shard = config.shard_index;
  std::vector<long> points;
  for (long p = 0; p < grid.points(); ++p)
    if (p % shard_count == shard) points.push_back(p);

  std::vector<PointResult> results(points.size());
  config.progress->start("workspace: grid positions", long(points.size()));
  parallel_for(config.jobs, long(points.size()), [&](long i) {
    results[i] = scan_point(manipulator, grid, points[i], sampling);
    config.progress->tick();
  });
  config.progress->finish();

  const int nphi = int(grid.phis.size());
  const double dphi = grid.dphi;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CsvTable table("workspace",
                 {{"point", "1", "grid position index (iy * nx + ix), the shard key (point % N == i)"},
                  {"x_m", "m", "platform position x"},
                  {"y_m", "m", "platform position y"},
                  {"order", "", "limb order (limbs by increasing q), or \"union\" of the six"},
                  {"phi_min_rad", "rad", "least reachable phi on the grid (empty: none)"},
                  {"phi_max_rad", "rad", "greatest reachable phi on the grid (empty: none)"},
                  {"extent_rad", "rad", "phi_max - phi_min (0: none or one grid phi)"},
                  {"measure_rad", "rad", "reachable grid phis times the spacing dphi"},
                  {"coverage", "1", "reachable grid phis / grid phis"},
                  {"runs", "1", "connected runs of reachable grid phis"},
                  {"poses_reached", "1", "grid phis with a stable within-limit equilibrium of this order"},
                  {"samples", "1", "within-limit redundancy samples of this order over the phi scan"},
                  {"analyses", "1", "dense stability analyses spent"},
                  {"capped_poses", "1", "grid phis where the analysis bound cut the search short"}});
  CsvTable poses("workspace_poses",
                 {{"point", "1", "grid position index"},
                  {"x_m", "m", "platform position x"},
                  {"y_m", "m", "platform position y"},
                  {"phi_rad", "rad", "platform orientation"},
                  {"order", "", "limb order"},
                  {"reached", "1", "1: a stable equilibrium of this order within the limits holds the pose"},
                  {"samples", "1", "within-limit samples of this order at the pose"},
                  {"stability_margin_Nm_per_rad", "N m/rad", "margin of the stable equilibrium found (empty: none)"}});
  std::vector<CsvColumn> extreme_columns = {{"point", "1", "grid position index"},
                                            {"x_m", "m", "platform position x"},
                                            {"y_m", "m", "platform position y"},
                                            {"order", "", "limb order"},
                                            {"end", "", "\"min\" or \"max\": which end of the order's range"},
                                            {"phi_rad", "rad", "the extreme grid phi"}};
  for (int j = 1; j <= 3; ++j) {
    extreme_columns.push_back({"q" + std::to_string(j) + "_m", "m", "input q" + std::to_string(j) + " that holds it"});
    extreme_columns.push_back(
        {"psi" + std::to_string(j) + "_rad", "rad", "input psi" + std::to_string(j) + " that holds it"});
  }
  extreme_columns.push_back({"stability_margin_Nm_per_rad", "N m/rad", "its stability margin"});
  CsvTable extremes("workspace_extremes", extreme_columns);

  // Per position: the six orders' measures and the union's.
  struct Summary {
    long p;
    std::array<RangeStats, kOrders> order;
    RangeStats uni;
  };
  std::vector<Summary> sums;
  int capped_total = 0, samplings = 0, warm_samplings = 0;
  double compute_s = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const long p = points[i];
    const PointResult& r = results[i];
    samplings += r.samplings;
    warm_samplings += r.warm_samplings;
    compute_s += r.time_s;
    const double x = grid.x(p), y = grid.y(p);
    Summary s{p, {}, {}};
    std::vector<char> any(nphi, 0);
    const auto add_row = [&](const std::string& name, const RangeStats& st, long samples, long analyses, long capped) {
      const bool some = st.count > 0;
      table.add({p, x, y, name, some ? grid.phis[st.first] : nan, some ? grid.phis[st.last] : nan,
                 some ? grid.phis[st.last] - grid.phis[st.first] : 0.0, st.count * dphi, double(st.count) / nphi,
                 (long long)st.runs, (long long)st.count, (long long)samples, (long long)analyses, (long long)capped});
    };
    long all_samples = 0, all_analyses = 0, all_capped = 0;
    for (int o = 0; o < kOrders; ++o) {
      std::vector<char> reached(nphi, 0);
      long samples = 0, analyses = 0, capped = 0;
      for (int k = 0; k < nphi; ++k) {
        const OrderAtPose& a = r.at[k][o];
        reached[k] = a.reached;
        any[k] |= a.reached;
        samples += a.samples;
        analyses += a.analyses;
        capped += a.capped;
        poses.add({p, x, y, grid.phis[k], kOrderNames[o], (long long)a.reached, (long long)a.samples,
                   a.reached ? a.margin : nan});
      }
      s.order[o] = stats_of(reached);
      add_row(kOrderNames[o], s.order[o], samples, analyses, capped);
      all_samples += samples;
      all_analyses += analyses;
      all_capped += capped;
      for (const auto& [end, k] : {std::pair<std::string, int>{"min", s.order[o].first}, {"max", s.order[o].last}}) {
        if (k < 0) continue;
        const OrderAtPose& a = r.at[k][o];
        std::vector<CsvCell> row = {p, x, y, kOrderNames[o], end, grid.phis[k]};
        for (int c = 0; c < 6; ++c) row.push_back(a.y(c));
        row.push_back(a.margin);
        extremes.add(row);
      }
    }
    capped_total += all_capped;
    s.uni = stats_of(any);
    add_row("union", s.uni, all_samples, all_analyses, all_capped);
    sums.push_back(s);
  }

  // The numbers: per position the best single order and the union; summed
  // over the positions, for each fixed order and for the union.
  const auto measure = [&](const RangeStats& st) { return st.count * dphi; };
  std::array<double, kOrders> order_sum{};
  double union_sum = 0.0, best_each_sum = 0.0, min_gain = std::numeric_limits<double>::infinity();
  int gain_points = 0;
  for (const Summary& s : sums) {
    double best = 0.0;
    for (int o = 0; o < kOrders; ++o) {
      order_sum[o] += measure(s.order[o]);
      best = std::max(best, measure(s.order[o]));
    }
    union_sum += measure(s.uni);
    best_each_sum += best;
    min_gain = std::min(min_gain, measure(s.uni) - best);
    gain_points += measure(s.uni) > best + 0.5 * dphi;
  }
  // The machine is mirror-symmetric about x = 0 (rails on the x axis,
  // attachments -a, 0, a): (x, phi, order) mirrors to (-x, -phi, the order
  // with limbs 1 and 3 swapped and reversed). Decisions that differ from
  // their mirror image can only be the sampler's misses: their share is an
  // honest error bar on the negative decisions.
  const std::array<int, kOrders> mirror = {0, 2, 1, 4, 3, 5};  // 1-3-2 <-> 2-1-3, 2-3-1 <-> 3-1-2
  long mirror_pairs = 0, mirror_defects = 0;
  {
    std::vector<long> slot(grid.points(), -1);
    for (std::size_t i = 0; i < points.size(); ++i) slot[points[i]] = long(i);
    const long nx = long(grid.xs.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      const long p = points[i], pm = (p / nx) * nx + (nx - 1 - p % nx);
      if (slot[pm] < 0) continue;
      for (int k = 0; k < nphi; ++k)
        for (int o = 0; o < kOrders; ++o) {
          ++mirror_pairs;
          mirror_defects += results[i].at[k][o].reached != results[slot[pm]].at[nphi - 1 - k][mirror[o]].reached;
        }
    }
  }
  const int best_order = int(std::max_element(order_sum.begin(), order_sum.end()) - order_sum.begin());
  const double best_sum = order_sum[best_order];
  const double to_deg = 180.0 / kPi;

  // The centre position (the grid's middle; absent from shards that do not hold it).
  const long centre = long(grid.ys.size() / 2) * long(grid.xs.size()) + long(grid.xs.size() / 2);
  const Summary* c = nullptr;
  for (const Summary& s : sums)
    if (s.p == centre) c = &s;

  nlohmann::ordered_json res;
  res["grid"] = {{"x_m", grid.xs}, {"y_m", grid.ys}, {"phi_rad", grid.phis}, {"dphi_rad", dphi},
                 {"points", grid.points()}, {"points_in_this_run", points.size()}};
  res["method"] =
      "per grid pose: redundancy sampling (random_seeds " + std::to_string(sampling.random_seeds) +
      ", step " + fmt(sampling.step, 2) +
      ", stable samples of the neighbouring phi as seeds), grouped by limb order, stability by the dense analysis "
      "(at most " + std::to_string(kMaxAnalyses) + " per order and pose); zero load";
  res["samplings"] = samplings;
  res["warm_samplings"] = warm_samplings;
  res["capped_order_poses"] = capped_total;
  res["compute_time_s"] = compute_s;
  nlohmann::ordered_json per_order = nlohmann::ordered_json::object();
  for (int o = 0; o < kOrders; ++o) per_order[kOrderNames[o]] = order_sum[o];
  res["summed_measure_rad"] = {{"orders", per_order},
                               {"union", union_sum},
                               {"best_order", kOrderNames[best_order]},
                               {"best_order_sum", best_sum},
                               {"best_order_per_point_sum", best_each_sum},
                               {"enlargement_over_best_order", best_sum > 0 ? union_sum / best_sum : nan},
                               {"enlargement_over_per_point_best", best_each_sum > 0 ? union_sum / best_each_sum : nan},
                               {"enlargement_over_home_order", order_sum[0] > 0 ? union_sum / order_sum[0] : nan}};
  res["mirror_check"] = {{"pairs", mirror_pairs}, {"differing", mirror_defects},
                         {"meaning", "(pose, order) decisions that differ from their mirror image (x, phi) -> "
                                     "(-x, -phi): sampler misses, an error bar on 'not reached'"}};
  if (c) {
    int cb = 0;
    for (int o = 0; o < kOrders; ++o)
      if (c->order[o].count > c->order[cb].count) cb = o;
    const auto range_json = [&](const RangeStats& st) {
      nlohmann::ordered_json j;
      j["phi_min_rad"] = st.count ? nlohmann::ordered_json(grid.phis[st.first]) : nlohmann::ordered_json();
      j["phi_max_rad"] = st.count ? nlohmann::ordered_json(grid.phis[st.last]) : nlohmann::ordered_json();
      j["measure_rad"] = measure(st);
      j["runs"] = st.runs;
      return j;
    };
    res["centre"] = {{"x_m", grid.x(centre)}, {"y_m", grid.y(centre)}, {"best_order", kOrderNames[cb]},
                     {"best", range_json(c->order[cb])}, {"union", range_json(c->uni)}};
    const auto line = [&](const std::string& what, const RangeStats& st) {
      return what + ": " +
             (st.count ? "phi " + fmt(grid.phis[st.first] * to_deg) + " .. " + fmt(grid.phis[st.last] * to_deg) +
                             " deg, measure " + fmt(measure(st) * to_deg) + " deg in " + std::to_string(st.runs) +
                             " run(s)"
                       : std::string("nothing reachable"));
    };
    out.table_lines.push_back("centre (x, y) = (" + fmt(grid.x(centre) * 1e3) + ", " + fmt(grid.y(centre) * 1e3) +
                              ") mm, phi grid " + fmt(grid.phis.front() * to_deg) + " .. " +
                              fmt(grid.phis.back() * to_deg) + " deg by " + fmt(dphi * to_deg) + " deg");
    out.table_lines.push_back("  " + line("best order " + kOrderNames[cb], c->order[cb]));
    out.table_lines.push_back("  " + line("union of the 6 orders", c->uni));
  }
  out.table_lines.push_back("summed over " + std::to_string(points.size()) + " positions (" +
                            std::to_string(grid.xs.size()) + " x " + std::to_string(grid.ys.size()) + " grid" +
                            (shard_count > 1 ? ", shard " + std::to_string(shard) + "/" + std::to_string(shard_count)
                                             : std::string()) +
                            ") [deg]:");
  std::string per;
  for (int o = 0; o < kOrders; ++o) per += (o ? ", " : "") + kOrderNames[o] + " " + fmt(order_sum[o] * to_deg, 0);
  out.table_lines.push_back("  per order: " + per);
  out.table_lines.push_back("  best order " + kOrderNames[best_order] + " " + fmt(best_sum * to_deg, 0) +
                            ", union " + fmt(union_sum * to_deg, 0) + " (x" +
                            fmt(best_sum > 0 ? union_sum / best_sum : nan, 2) + "), per-position best " +
                            fmt(best_each_sum * to_deg, 0) + " (union x" +
                            fmt(best_each_sum > 0 ? union_sum / best_each_sum : nan, 2) + ")");
  out.table_lines.push_back("  home order 1-2-3 alone (drives that cannot pass) " + fmt(order_sum[0] * to_deg, 0) +
                            ": union x" + fmt(order_sum[0] > 0 ? union_sum / order_sum[0] : nan, 2));
  out.table_lines.push_back("  mirror check (x, phi, order) <-> (-x, -phi, mirrored order): " +
                            std::to_string(mirror_defects) + " of " + std::to_string(mirror_pairs) +
                            " decisions differ (sampler misses)");
  if (capped_total > 0)
    out.table_lines.push_back("  " + std::to_string(capped_total) +
                              " (pose, order) searches cut short by the analysis bound");

  {
    Claim cl;
    cl.statement = "at every grid position the union of the limb orders' orientation ranges is at least the best "
                   "single order's (by construction on the common phi grid)";
    cl.holds = !sums.empty() && min_gain >= -1e-12;
    cl.numbers = "least union - best over " + std::to_string(sums.size()) + " positions: " +
                 fmt(min_gain * to_deg) + " deg; strictly larger at " + std::to_string(gain_points) + " positions";
    out.claims.push_back(cl);
  }
  {
    Claim cl;
    cl.statement = "reconfiguring the limb order enlarges the orientation workspace (summed over the grid) beyond "
                   "the best single order (the seed paper's claim)";
    cl.holds = union_sum > best_sum + 0.5 * dphi;
    cl.numbers = "union " + fmt(union_sum * to_deg, 0) + " deg against " + fmt(best_sum * to_deg, 0) +
                 " deg for order " + kOrderNames[best_order] + ": x" +
                 fmt(best_sum > 0 ? union_sum / best_sum : nan, 2) + " (against the best order at each position, " +
                 fmt(best_each_sum * to_deg, 0) + " deg: x" + fmt(best_each_sum > 0 ? union_sum / best_each_sum : nan, 2) +
                 ")";
    out.claims.push_back(cl);
  }
  if (c) {
    int cb = 0;
    for (int o = 0; o < kOrders; ++o)
      if (c->order[o].count > c->order[cb].count) cb = o;
    Claim cl;
    cl.statement = "at the centre position the union reaches more orientations than the best single order";
    cl.holds = c->uni.count > c->order[cb].count;
    cl.numbers = "union " + fmt(measure(c->uni) * to_deg) + " deg against " + fmt(measure(c->order[cb]) * to_deg) +
                 " deg for order " + kOrderNames[cb];
    out.claims.push_back(cl);
  }

  out.summary = res;
  out.tables = {table, poses, extremes};
  out.figures = {"workspace_orders.png", "workspace_union.png"};
  out.ran = !points.empty();
  out.message = out.ran ? "" : "this shard holds no grid position";
  return out;
}

}  // namespace ppcm::experiments
