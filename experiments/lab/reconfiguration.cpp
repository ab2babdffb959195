// The reconfiguration experiment (the seed paper's Fig. 7): a planned
// sequence of four steps that changes the limb order and a strip's bending
// (docs/model.md §11), every point of every step a stable equilibrium within
// the input limits, checked by continuation (follow_path, docs/model.md §5).
//
//   frame 0  start: phi = 0, order 1-2-3, bending B
//   step 1   a large rotation to the right (phi < 0) in order 3-1-2, bending B
//   step 2   back to phi = 0 in order 1-2-3, bending B
//   step 3   the same pose with the middle strip's bending flipped (B')
//   step 4   a large rotation to the left (phi > 0) in order 2-3-1, bending B'
//
// Planner. Candidate configurations are the stable samples of the whole
// redundancy (sample_redundancy) at a ladder of poses between the targets.
// A step is a lazy shortest-path search on the graph whose nodes are those
// samples (with the bending the step allows) and whose edges are straight
// segments in the inputs: the shortest path is taken, its edges are checked
// by continuation one by one, an edge that fails (fold, snap, loss of
// stability, a bending change, another equilibrium at its end) is removed
// and the search runs again. The start is joined to every goal directly, so
// the straight segment is always tried first when it is the shortest. The
// nodes are first the target pose's samples only; the whole ladder is
// sampled (seconds per pose at n = 20) only for a step that needs it. The
// rotation of steps 1 and 4 is the largest rung of the ladder for which the
// four steps can be planned. Everything is seeded: the same run gives the
// same plan.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <queue>
#include <set>
#include <sstream>

#include "experiments.hpp"
#include "parallel.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/path.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm::experiments {
namespace {

using Bending = std::array<int, 3>;

std::string fmt(double v, int digits = 4) {
  std::ostringstream os;
  os.precision(digits);
  os << v;
  return os.str();
}

std::string bending_text(const Bending& b) {
  std::string s;
  for (int j = 0; j < 3; ++j) s += std::string(j ? "," : "") + (b[j] > 0 ? "+1" : b[j] < 0 ? "-1" : "0");
  return s;
}

// One stable equilibrium the planner may pass through.
struct Config {
  ForwardResult eq;  // analysed, state exact (|r| <= 1e-10)
  Inputs u = Inputs::Zero();
  Pose pose = Pose::Zero();
  std::string order;
  Bending bending{};
  double margin = 0.0;
  int pose_index = -1;  // in the ladder of poses; -1: not from a sampling
};

Config make_config(const ForwardResult& eq, int pose_index) {
  Config c;
  c.eq = eq;
  c.u = eq.inputs;
  c.pose = eq.shape->pose;
  c.order = limb_order(eq.inputs);
  c.bending = eq.shape->bending;
  c.margin = eq.analysis.stability_margin;
  c.pose_index = pose_index;
  return c;
}

// The stable samples of the redundancy at one pose, solved forward from
// their own state (the round trip) so that each carries its analysis.
std::vector<Config> stable_samples(const std::shared_ptr<const Manipulator>& m, const Pose& pose, int pose_index,
                                   const RedundancySamplingOptions& options) {
  const RedundancySampling s = sample_redundancy(m, pose, Wrench::Zero(), options);
  InverseEquilibrium problem(m, pose, Wrench::Zero());
  const std::unique_ptr<ForwardBackend> newton = make_forward_backend("newton");
  std::vector<Config> out;
  for (const RedundancySample& sample : s.samples) {
    if (!inputs_within_limits(m->model, sample.y.head<6>())) continue;
    const ForwardResult r = round_trip(problem, sample.y, *newton, /*require_stable=*/true);
    if (!r.report.converged() || !r.has_equilibrium() || !r.analysis.stable) continue;
    // The round trip must stay at the sampled pose (a stable equilibrium
    // elsewhere at these inputs is another configuration).
    if ((r.shape->pose - pose).lpNorm<Eigen::Infinity>() > 1e-8) continue;
    out.push_back(make_config(r, pose_index));
  }
  return out;
}

// Which bending each strip may have along a step: +-1 fixed, 0 free.
using BendingRule = std::array<int, 3>;

bool bending_allowed(const Bending& b, const BendingRule& rule) {
  for (int j = 0; j < 3; ++j)
    if (rule[j] != 0 && b[j] != rule[j]) return false;
  return true;
}

// The distance of the planner: inputs in the metric of the redundancy walk
// (q in strip lengths, psi in rad).
double input_distance(const Inputs& a, const Inputs& b, double L) {
  return (scaled_inputs(a, L) - scaled_inputs(b, L)).norm();
}

// A straight input segment checked by continuation.
struct Edge {
  bool ok = false;
  std::string why;  // when not ok
  std::vector<PathPoint> points;
};

Edge check_edge(const std::shared_ptr<const Manipulator>& m, const Config& from, const Config& to,
                const BendingRule& rule, int steps) {
  Edge e;
  PathOptions opt;
  opt.steps = steps;
  opt.snap = false;          // a fold is a failure of the edge: no need to look for the snap target
  opt.max_points = 4000;
  opt.time_limit_s = 5.0;    // a continuation that crawls is not a plan
  const PathResult r = follow_path(m, from.eq, to.u, Wrench::Zero(), opt);
  for (const PathEvent& ev : r.events) {
    if (ev.type == PathEventType::kFold || ev.type == PathEventType::kSnap) {
      e.why = std::string(to_string(ev.type)) + " at t = " + fmt(ev.t);
      return e;
    }
  }
  if (!r.converged()) {
    e.why = "continuation did not reach t = 1: " + r.message();
    return e;
  }
  for (const PathPoint& p : r.points) {
    if (!p.stable || !(p.stability_margin > 0.0)) {
      e.why = "loses stability at t = " + fmt(p.t);
      return e;
    }
    if (!bending_allowed(p.bending, rule)) {
      e.why = "bending becomes " + bending_text(p.bending) + " at t = " + fmt(p.t);
      return e;
    }
  }
  // The continuation must arrive at the node's own equilibrium (the inputs
  // may hold several): the tolerance of find_modes' duplicates.
  if (!r.end.has_equilibrium() ||
      !same_equilibrium(m->model, r.end.state, to.eq.state, ModesOptions{}.duplicate_tolerance)) {
    e.why = "arrives at another equilibrium at the end inputs";
    return e;
  }
  e.ok = true;
  e.points = r.points;
  return e;
}

// One step of the plan: the configurations passed and the path points.
struct StepPlan {
  bool ok = false;
  std::string why;
  std::vector<int> nodes;                 // indices in the step's node list, start first
  std::vector<std::vector<PathPoint>> segments;
  int edges_checked = 0;
  int edges_failed = 0;
  std::string first_failure;              // the direct segment's (or first) failure, for the report
};

// Lazy shortest path (Bohlin & Kavraki's lazy PRM): Dijkstra on edges not
// yet known to fail; check the edges of the path found; drop a failing one
// and search again.
StepPlan plan_step(const std::shared_ptr<const Manipulator>& m, const std::vector<Config>& nodes, int start,
                   const std::vector<int>& goals, const BendingRule& rule, double radius, int steps,
                   int max_checks, Progress* progress) {
  StepPlan plan;
  const double L = m->characteristic_length;
  const int N = int(nodes.size());
  std::set<int> goal_set(goals.begin(), goals.end());
  // Adjacency: pairs within `radius`, and the start to every goal.
  std::vector<std::vector<std::pair<int, double>>> adj(N);
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      const double d = input_distance(nodes[a].u, nodes[b].u, L);
      const bool direct = (a == start && goal_set.count(b)) || (b == start && goal_set.count(a));
      if (d <= radius || direct) {
        adj[a].push_back({b, d});
        adj[b].push_back({a, d});
      }
    }
  // A small cost per edge prefers fewer via-points among paths of similar length.
  constexpr double kEdgeCost = 0.05;
  std::map<std::pair<int, int>, bool> known;  // (from, to) -> passes
  std::map<std::pair<int, int>, std::vector<PathPoint>> points;
  while (plan.edges_checked < max_checks) {
    std::vector<double> dist(N, std::numeric_limits<double>::infinity());
    std::vector<int> prev(N, -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    dist[start] = 0.0;
    queue.push({0.0, start});
    int reached = -1;
    while (!queue.empty()) {
      const auto [d, a] = queue.top();
      queue.pop();
      if (d > dist[a]) continue;
      if (goal_set.count(a)) {
        reached = a;
        break;
      }
      for (const auto& [b, w] : adj[a]) {
        const auto k = known.find({a, b});
        if (k != known.end() && !k->second) continue;
        if (d + w + kEdgeCost < dist[b]) {
          dist[b] = d + w + kEdgeCost;
          prev[b] = a;
          queue.push({dist[b], b});
        }
      }
    }
    if (reached < 0) {
      plan.why = "no path of stable configurations left in the graph (" + std::to_string(plan.edges_checked) +
                 " segments checked, " + std::to_string(plan.edges_failed) + " failed" +
                 (plan.first_failure.empty() ? "" : "; the first: " + plan.first_failure) + ")";
      return plan;
    }
    std::vector<int> route;
    for (int a = reached; a >= 0; a = prev[a]) route.push_back(a);
    std::reverse(route.begin(), route.end());
    bool all = true;
    for (std::size_t k = 0; k + 1 < route.size(); ++k) {
      const std::pair<int, int> key{route[k], route[k + 1]};
      if (known.count(key)) continue;
      const Edge e = check_edge(m, nodes[route[k]], nodes[route[k + 1]], rule, steps);
      ++plan.edges_checked;
      progress->tick();
      known[key] = e.ok;
      if (!e.ok) {
        ++plan.edges_failed;
        if (plan.first_failure.empty()) plan.first_failure = e.why;
        all = false;
        break;
      }
      points[key] = e.points;
      if (plan.edges_checked >= max_checks) break;
    }
    if (all) {
      bool complete = true;  // false: the check budget ran out inside the route
      for (std::size_t k = 0; k + 1 < route.size(); ++k)
        if (!known.count({route[k], route[k + 1]}) || !known[{route[k], route[k + 1]}]) complete = false;
      if (complete) {
        plan.ok = true;
        plan.nodes = route;
        for (std::size_t k = 0; k + 1 < route.size(); ++k) plan.segments.push_back(points[{route[k], route[k + 1]}]);
        return plan;
      }
    }
  }
  plan.why = "no checked path within " + std::to_string(max_checks) + " segment checks (" +
             std::to_string(plan.edges_failed) + " failed" +
             (plan.first_failure.empty() ? "" : "; the first: " + plan.first_failure) + ")";
  return plan;
}

struct StepSpec {
  std::string name;
  Pose target;
  std::string order;   // asked at the end
  Bending bending;     // asked at the end
  BendingRule rule;    // allowed along the way
  std::vector<int> ladder;  // pose indices whose samples are nodes
};

}  // namespace

ExperimentOutcome run_reconfiguration(const ExperimentConfig& config) {
  ExperimentOutcome out;
  const Model& model = config.model;
  const auto m = make_manipulator(model);
  const double L = m->characteristic_length;

  // The targets. The platform is held 0.88 L (0.22 m) above the rail: low
  // enough that every strip is clearly bent (its bending direction is
  // defined and a flip is a real change of shape), high enough for large
  // rotations.
  const double y_t = 0.88 * L;
  // The ladder of poses whose samples are the candidate via-points: phi in
  // steps of dphi up to +-phi_max, plus two raised poses at phi = 0 where the
  // strips are straighter (for the bending flip). The rotation of steps 1
  // and 4 is the largest rung, from phi_max down to 0.4 rad, at which all
  // four target modes have stable samples and the four steps can be planned
  // (beyond 0.7 rad the sampling finds no stable 3-1-2 / 2-3-1 samples with
  // a common signature).
  const double dphi = config.quick ? 0.2 : 0.1;
  const double phi_max = config.quick ? 0.6 : 0.7;
  const double phi_min = 0.4;
  std::vector<Pose> ladder;
  const int half = int(std::lround(phi_max / dphi));
  for (int k = -half; k <= half; ++k) ladder.push_back(Pose(0.0, y_t, std::round(k * dphi * 1e9) / 1e9));
  const int i_zero = half;
  std::vector<int> raised;
  for (double dy : {0.04 * L, 0.08 * L}) {
    raised.push_back(int(ladder.size()));
    ladder.push_back(Pose(0.0, y_t + dy, 0.0));
  }

  RedundancySamplingOptions sampling;
  sampling.seed = 7;  // deterministic
  sampling.stressed_seeds = 0;  // the ladder's orders are found without them (and its record was made so)
  if (config.quick) {
    sampling.random_seeds = 40;
    sampling.step = 0.8;
  } else {
    sampling.random_seeds = 120;
    sampling.step = 0.5;
  }
  // Samplings cost seconds each at n = 20: they are made only when a pose is
  // needed (the targets first; the ladder only when a straight segment
  // fails), several at once over config.jobs threads.
  std::vector<std::optional<std::vector<Config>>> pools(ladder.size());
  const auto ensure = [&](std::vector<int> wanted) {
    std::vector<int> missing;
    for (int i : wanted)
      if (!pools[i] && std::find(missing.begin(), missing.end(), i) == missing.end()) missing.push_back(i);
    if (missing.empty()) return;
    config.progress->start("reconfiguration: sampling the redundancy at " + std::to_string(missing.size()) + " poses",
                           long(missing.size()));
    std::vector<std::vector<Config>> got(missing.size());
    parallel_for(config.jobs, long(missing.size()), [&](long k) {
      got[k] = stable_samples(m, ladder[missing[k]], missing[k], sampling);
      config.progress->tick();
    });
    config.progress->finish();
    for (std::size_t k = 0; k < missing.size(); ++k) pools[missing[k]] = std::move(got[k]);
  };

  const auto goals_in = [&](const std::vector<Config>& nodes, const Pose& pose, const std::string& order,
                            const Bending& b) {
    std::vector<int> g;
    for (int k = 0; k < int(nodes.size()); ++k)
      if (nodes[k].order == order && nodes[k].bending == b && (nodes[k].pose - pose).lpNorm<Eigen::Infinity>() <= 1e-8)
        g.push_back(k);
    return g;
  };
  const auto flipped = [](Bending b) {
    b[1] = -b[1];
    return b;
  };

  // A plan for one rotation and one signature: the frames, the steps.
  struct Waypoint {
    Config config;
    int step = 0;        // 0: the start; else the step it ends or passes
    std::string kind;    // start, via, target
  };
  struct Plan {
    double rotation = 0.0;
    Bending bending{};
    std::vector<StepSpec> specs;
    std::vector<StepPlan> steps;
    std::vector<Waypoint> waypoints;
    int steps_done = 0;
    std::string failure;
  };
  const int max_checks = config.quick ? 60 : 150;
  const double radius = 2.5 * sampling.step;
  const int path_steps = 50;  // ppcm path's default resolution

  const auto plan_with = [&](int h, const Bending& B) {
    Plan plan;
    plan.rotation = std::round(h * dphi * 1e9) / 1e9;
    plan.bending = B;
    const Bending B2 = flipped(B);
    const int i_right = i_zero - h, i_left = i_zero + h;
    std::vector<int> right_side, left_side, flip_side{i_zero};
    for (int k = i_right; k <= i_zero; ++k) right_side.push_back(k);
    for (int k = i_zero; k <= i_left; ++k) left_side.push_back(k);
    flip_side.push_back(i_zero - 1);
    flip_side.push_back(i_zero + 1);
    for (int k : raised) flip_side.push_back(k);
    plan.specs = {
        {"large rotation to the right in 3-1-2", ladder[i_right], "3-1-2", B, B, right_side},
        {"horizontal in 1-2-3, same bending", ladder[i_zero], "1-2-3", B, B, right_side},
        {"horizontal in 1-2-3, middle strip flipped", ladder[i_zero], "1-2-3", B2, {B[0], 0, B[2]}, flip_side},
        {"large rotation to the left in 2-3-1", ladder[i_left], "2-3-1", B2, B2, left_side},
    };
    const std::array<int, 4> target_index{i_right, i_zero, i_zero, i_left};
    // The start: the stable 1-2-3 sample with bending B at phi = 0 of the
    // largest margin (the most robust place to begin).
    const std::vector<Config>& zero = *pools[i_zero];
    const std::vector<int> starts = goals_in(zero, ladder[i_zero], "1-2-3", B);
    int best = starts.front();
    for (int k : starts)
      if (zero[k].margin > zero[best].margin) best = k;
    Config current = zero[best];
    plan.waypoints.push_back({current, 0, "start"});
    for (int s = 0; s < 4; ++s) {
      const StepSpec& spec = plan.specs[s];
      StepPlan sp;
      std::vector<Config> nodes;
      // First the target's own samples (the straight segment and via-points
      // at the target pose), then the whole ladder of the step.
      for (int attempt = 0; attempt < 2 && !sp.ok; ++attempt) {
        std::vector<int> use{target_index[s]};
        if (attempt == 1) {
          use = spec.ladder;
          ensure(use);
        }
        nodes = {current};
        for (int k : use)
          for (const Config& c : *pools[k])
            if (bending_allowed(c.bending, spec.rule) && input_distance(c.u, current.u, L) > 1e-9) nodes.push_back(c);
        const std::vector<int> goals = goals_in(nodes, spec.target, spec.order, spec.bending);
        if (goals.empty()) {
          sp.why = "no stable sample of the asked mode at the target";
          break;
        }
        config.progress->start("reconfiguration: step " + std::to_string(s + 1) + " segments", max_checks);
        const std::string before = sp.first_failure;
        sp = plan_step(m, nodes, 0, goals, spec.rule, radius, path_steps, max_checks, config.progress);
        if (sp.first_failure.empty()) sp.first_failure = before;
        config.progress->finish();
      }
      plan.steps.push_back(sp);
      if (!sp.ok) {
        plan.failure = "step " + std::to_string(s + 1) + " (" + spec.name + ", rotation " + fmt(plan.rotation, 2) +
                       " rad, bending " + bending_text(B) + "): " + sp.why;
        break;
      }
      for (std::size_t k = 1; k < sp.nodes.size(); ++k)
        plan.waypoints.push_back({nodes[sp.nodes[k]], s + 1, k + 1 == sp.nodes.size() ? "target" : "via"});
      current = nodes[sp.nodes.back()];
      plan.steps_done = s + 1;
    }
    return plan;
  };

  // The largest rotation first; for each, the bending signature B whose four
  // target sets (3-1-2 at the right rotation and 1-2-3 at phi = 0 with B;
  // 1-2-3 at phi = 0 and 2-3-1 at the left rotation with B') are all
  // populated, the largest smallest set first (more candidates, more chances
  // of a stable connection); ties by the signature, so the choice is
  // deterministic. At most two signatures per rotation.
  std::vector<Plan> plans;
  std::string failures;
  const int h_min = int(std::lround(phi_min / dphi));
  for (int h = half; h >= h_min; --h) {
    ensure({i_zero - h, i_zero, i_zero + h});
    std::vector<std::pair<int, Bending>> signatures;
    for (int code = 0; code < 8; ++code) {
      const Bending b{code & 4 ? -1 : 1, code & 2 ? -1 : 1, code & 1 ? -1 : 1};
      const int n = std::min({int(goals_in(*pools[i_zero - h], ladder[i_zero - h], "3-1-2", b).size()),
                              int(goals_in(*pools[i_zero], ladder[i_zero], "1-2-3", b).size()),
                              int(goals_in(*pools[i_zero], ladder[i_zero], "1-2-3", flipped(b)).size()),
                              int(goals_in(*pools[i_zero + h], ladder[i_zero + h], "2-3-1", flipped(b)).size())});
      if (n > 0) signatures.push_back({-n, b});
    }
    std::stable_sort(signatures.begin(), signatures.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    if (signatures.empty())
      failures += (failures.empty() ? "" : "; ") + std::string("rotation ") + fmt(h * dphi, 2) +
                  " rad: no bending signature has stable samples in all four target modes";
    for (int k = 0; k < int(signatures.size()) && k < 2; ++k) {
      plans.push_back(plan_with(h, signatures[k].second));
      if (plans.back().steps_done == 4) break;
      failures += (failures.empty() ? "" : "; ") + plans.back().failure;
    }
    if (!plans.empty() && plans.back().steps_done == 4) break;
  }
  nlohmann::ordered_json pool_summary = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < ladder.size(); ++i) {
    if (!pools[i]) continue;
    std::map<std::string, int> by_mode;
    for (const Config& c : *pools[i]) ++by_mode[c.order + " " + bending_text(c.bending)];
    pool_summary.push_back({{"pose", {ladder[i](0), ladder[i](1), ladder[i](2)}},
                            {"stable_samples", pools[i]->size()},
                            {"stable_samples_by_mode", by_mode}});
  }
  out.summary["samplings"] = pool_summary;
  if (plans.empty()) {
    out.ran = false;
    out.message = "nothing to plan: " + failures;
    return out;
  }
  // The full plan, else the one that got furthest (its failure reported).
  const Plan* chosen = &plans.front();
  for (const Plan& p : plans)
    if (p.steps_done > chosen->steps_done) chosen = &p;
  const Plan& plan = *chosen;
  const bool complete = plan.steps_done == 4;

  // Tables.
  CsvTable points("reconfiguration_path",
                  {{"step", "1", "step of the plan (1-4)"},
                   {"segment", "1", "straight input segment within the step (0-based)"},
                   {"point", "1", "point index within the step (0-based)"},
                   {"t", "1", "continuation parameter on the segment, 0 to 1"},
                   {"path_coordinate", "1", "arclength in the inputs from the start (q in strip lengths, psi in rad)"},
                   {"q1_m", "m", "prismatic input of limb 1"},
                   {"psi1_rad", "rad", "revolute input of limb 1"},
                   {"q2_m", "m", "prismatic input of limb 2"},
                   {"psi2_rad", "rad", "revolute input of limb 2"},
                   {"q3_m", "m", "prismatic input of limb 3"},
                   {"psi3_rad", "rad", "revolute input of limb 3"},
                   {"x_m", "m", "platform x"},
                   {"y_m", "m", "platform y"},
                   {"phi_rad", "rad", "platform angle"},
                   {"stable", "1", "1: strict local minimum of the energy (docs/model.md §7)"},
                   {"stability_margin_Nm_per_rad", "N m/rad", "smallest eigenvalue of the reduced Hessian"},
                   {"within_limits", "1", "1: every input within its limits"},
                   {"limb_order", "", "limbs by increasing q (docs/model.md §11)"},
                   {"bending1", "1", "bending direction of strip 1 (+1 left, -1 right, 0 straight)"},
                   {"bending2", "1", "bending direction of strip 2"},
                   {"bending3", "1", "bending direction of strip 3"},
                   {"energy_J", "J", "potential energy V"}});
  CsvTable frames("reconfiguration_waypoints",
                  {{"frame", "1", "key configuration index, in the order of the plan"},
                   {"kind", "", "start, via (an intermediate configuration of a step) or target (a step's end)"},
                   {"step", "1", "the step it belongs to (0: the start)"},
                   {"q1_m", "m", "prismatic input of limb 1"},
                   {"psi1_rad", "rad", "revolute input of limb 1"},
                   {"q2_m", "m", "prismatic input of limb 2"},
                   {"psi2_rad", "rad", "revolute input of limb 2"},
                   {"q3_m", "m", "prismatic input of limb 3"},
                   {"psi3_rad", "rad", "revolute input of limb 3"},
                   {"x_m", "m", "platform x"},
                   {"y_m", "m", "platform y"},
                   {"phi_rad", "rad", "platform angle"},
                   {"stability_margin_Nm_per_rad", "N m/rad", "smallest eigenvalue of the reduced Hessian"},
                   {"limb_order", "", "limbs by increasing q"},
                   {"bending1", "1", "bending direction of strip 1"},
                   {"bending2", "1", "bending direction of strip 2"},
                   {"bending3", "1", "bending direction of strip 3"},
                   {"energy_J", "J", "potential energy V"}});
  CsvTable shapes("reconfiguration_shapes",
                  {{"frame", "1", "key configuration (reconfiguration_waypoints.frame)"},
                   {"limb", "1", "strip 1-3"},
                   {"node", "1", "polyline point from the base (0) to the tip"},
                   {"x_m", "m", "point x"},
                   {"y_m", "m", "point y"}});
  for (std::size_t f = 0; f < plan.waypoints.size(); ++f) {
    const Waypoint& w = plan.waypoints[f];
    const Config& c = w.config;
    frames.add({(long long)f, w.kind, (long long)w.step, c.u(0), c.u(1), c.u(2), c.u(3), c.u(4), c.u(5), c.pose(0),
                c.pose(1), c.pose(2), c.margin, c.order, (long long)c.bending[0], (long long)c.bending[1],
                (long long)c.bending[2], c.eq.shape->energy});
    for (int j = 0; j < 3; ++j)
      for (std::size_t k = 0; k < c.eq.shape->points[j].size(); ++k)
        shapes.add({(long long)f, (long long)(j + 1), (long long)k, c.eq.shape->points[j][k](0),
                    c.eq.shape->points[j][k](1)});
  }

  // Path points, and what the claims need.
  long n_points = 0, n_unstable = 0, n_outside = 0, order_changes = 0, order_changes_without_crossing = 0;
  double least_margin = std::numeric_limits<double>::infinity();
  double max_jump_inputs = 0.0, max_jump_pose = 0.0, coordinate = 0.0;
  std::optional<PathPoint> previous;
  std::vector<std::string> change_list;
  nlohmann::ordered_json step_summary = nlohmann::ordered_json::array();
  for (int s = 0; s < plan.steps_done; ++s) {
    const StepPlan& sp = plan.steps[s];
    long index = 0;
    double step_margin = std::numeric_limits<double>::infinity();
    for (std::size_t g = 0; g < sp.segments.size(); ++g) {
      for (std::size_t k = 0; k < sp.segments[g].size(); ++k) {
        const PathPoint& p = sp.segments[g][k];
        if (previous && k == 0) continue;  // the segment's start is the previous segment's end
        if (previous) {
          const double du = input_distance(p.inputs, previous->inputs, L);
          coordinate += du;
          max_jump_inputs = std::max(max_jump_inputs, du);
          max_jump_pose = std::max(max_jump_pose, (p.pose - previous->pose).lpNorm<Eigen::Infinity>());
          if (p.limb_order != previous->limb_order) {
            ++order_changes;
            bool crossed = false;
            for (int a = 0; a < 3; ++a)
              for (int b = a + 1; b < 3; ++b)
                if ((p.inputs(2 * a) - p.inputs(2 * b)) * (previous->inputs(2 * a) - previous->inputs(2 * b)) <= 0.0)
                  crossed = true;
            if (!crossed) ++order_changes_without_crossing;
            change_list.push_back(previous->limb_order + " -> " + p.limb_order + " (step " + std::to_string(s + 1) +
                                  ")");
          }
        }
        const bool inside = inputs_within_limits(model, p.inputs);
        ++n_points;
        if (!p.stable || !(p.stability_margin > 0)) ++n_unstable;
        if (!inside) ++n_outside;
        least_margin = std::min(least_margin, p.stability_margin);
        step_margin = std::min(step_margin, p.stability_margin);
        points.add({(long long)(s + 1), (long long)g, (long long)index++, p.t, coordinate, p.inputs(0), p.inputs(1),
                    p.inputs(2), p.inputs(3), p.inputs(4), p.inputs(5), p.pose(0), p.pose(1), p.pose(2),
                    (long long)p.stable, p.stability_margin, (long long)inside, p.limb_order, (long long)p.bending[0],
                    (long long)p.bending[1], (long long)p.bending[2], p.energy});
        previous = p;
      }
    }
    const PathPoint& end = sp.segments.back().back();
    const StepSpec& spec = plan.specs[s];
    step_summary.push_back({{"step", s + 1},
                            {"name", spec.name},
                            {"target_pose", {spec.target(0), spec.target(1), spec.target(2)}},
                            {"asked_order", spec.order},
                            {"asked_bending", spec.bending},
                            {"points", index},
                            {"segments", sp.segments.size()},
                            {"segments_checked", sp.edges_checked},
                            {"segments_failed", sp.edges_failed},
                            {"first_failed_segment", sp.first_failure},
                            {"least_stability_margin_Nm_per_rad", step_margin},
                            {"end_pose", {end.pose(0), end.pose(1), end.pose(2)}},
                            {"end_order", end.limb_order},
                            {"end_bending", end.bending}});
    std::ostringstream line;
    line << "step " << s + 1 << "  phi " << std::showpos << fmt(spec.target(2), 3) << std::noshowpos << " rad  "
         << spec.order << " " << bending_text(spec.bending) << "  " << index << " points, " << sp.segments.size()
         << " segment(s), least margin " << fmt(step_margin, 3) << " N m/rad, end " << end.limb_order << " "
         << bending_text(end.bending) << " phi " << fmt(end.pose(2), 4);
    out.table_lines.push_back(line.str());
  }
  for (int s = plan.steps_done; s < 4; ++s)
    out.table_lines.push_back("step " + std::to_string(s + 1) + "  " + plan.specs[s].name + ": NOT PLANNED" +
                              (s == plan.steps_done ? " - " + plan.failure : ""));

  // Claims.
  {
    std::ostringstream os;
    os << n_points << " points over " << plan.steps_done << " of 4 steps: " << n_unstable << " unstable, "
       << n_outside << " outside the limits; least margin " << fmt(least_margin, 4) << " N m/rad";
    out.claims.push_back({"every point of the planned path is a stable equilibrium within the input limits",
                          complete && n_points > 0 && n_unstable == 0 && n_outside == 0, os.str()});
  }
  {
    bool all = complete;
    std::ostringstream os;
    for (int s = 0; s < plan.steps_done; ++s) {
      const PathPoint& end = plan.steps[s].segments.back().back();
      const StepSpec& spec = plan.specs[s];
      const double e = (end.pose - spec.target).lpNorm<Eigen::Infinity>();
      // The end is the target sample's own equilibrium, exact to the
      // corrector tolerance: 1e-8 is the round trip's pose tolerance.
      const bool ok = e <= 1e-8 && end.limb_order == spec.order && end.bending == spec.bending;
      all = all && ok;
      os << (s ? "; " : "") << "step " << s + 1 << ": pose error " << fmt(e, 2) << ", " << end.limb_order << " "
         << bending_text(end.bending) << (ok ? "" : " (asked " + spec.order + " " + bending_text(spec.bending) + ")");
    }
    if (!complete) os << (plan.steps_done ? "; " : "") << plan.failure;
    out.claims.push_back({"each step ends at its target pose with the asked limb order and bending", all, os.str()});
  }
  {
    std::ostringstream os;
    os << order_changes << " order changes, " << order_changes_without_crossing << " without two q crossing";
    for (const std::string& c : change_list) os << "; " << c;
    out.claims.push_back({"the limb order changes only where two prismatic inputs cross",
                          complete && order_changes_without_crossing == 0 && order_changes >= 3, os.str()});
  }
  {
    std::ostringstream os;
    os << "largest change between consecutive points: " << fmt(max_jump_inputs, 3)
       << " in the inputs (q/L, rad), " << fmt(max_jump_pose, 3) << " in the pose (m, rad); no fold and no snap";
    // Continuation steps are at most 1/50 of the segment's arclength: at
    // most a few hundredths here. 0.1 (inputs) and 0.05 (pose) lie between
    // that and a snap, which moves the platform by centimetres and tenths
    // of a radian at once (docs/model.md §11).
    out.claims.push_back({"the path is continuous (no snap between consecutive points)",
                          complete && max_jump_inputs < 0.1 && max_jump_pose < 0.05, os.str()});
  }

  out.tables = {points, frames, shapes};
  out.figures = {"reconfiguration_frames.png", "reconfiguration_inputs.png"};
  out.summary["bending_B"] = plan.bending;
  out.summary["bending_B_flipped"] = flipped(plan.bending);
  out.summary["target_y_m"] = y_t;
  out.summary["rotation_rad"] = plan.rotation;
  out.summary["complete"] = complete;
  out.summary["failure"] = plan.failure;
  out.summary["signatures_tried"] = int(plans.size());
  out.summary["points"] = n_points;
  out.summary["least_stability_margin_Nm_per_rad"] = least_margin;
  out.summary["order_changes"] = change_list;
  out.summary["steps"] = step_summary;
  out.ran = plan.steps_done > 0 || !plan.waypoints.empty();
  out.message = complete ? "four steps planned, every point checked by continuation"
                         : "plan incomplete: " + plan.failure + (failures.empty() ? "" : " (tried: " + failures + ")");
  return out;
}

}  // namespace ppcm::experiments
