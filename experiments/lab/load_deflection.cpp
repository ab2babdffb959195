// `ppcm experiment load-deflection`: the three redundancy sets (the paper's
// Fig. 2 a-c) under a force on the platform origin, 0 to 6 N, to the right
// (+x) and downwards (-y): the paper's Fig. 6. Each curve is followed by
// continuation (follow_path, load ramp) from the set's zero-load
// equilibrium, one newton at a time, so that every whole newton is an exact
// end point; folds and snaps on the way are reported.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "experiments.hpp"
#include "ppcm/solvers/path.hpp"
#include "redundancy_sets.hpp"

namespace ppcm::experiments {

namespace {

constexpr int kMaxForce = 6;  // [N], in 1 N steps (the paper's loads)

struct Direction {
  const char* name;     // "+x", "-y"
  Wrench unit;          // the force per newton
  int axis;             // 0: x, 1: y
  double sign;          // displacement along the force = sign * (pose(axis) - pose0(axis))
};
const Direction kDirections[2] = {{"+x", Wrench(1, 0, 0), 0, 1.0}, {"-y", Wrench(0, -1, 0), 1, -1.0}};

struct Curve {
  int set = 0, direction = 0;
  double compliance = 0.0;  // C_ff of the set at zero load along the force [m/N]
  std::vector<PathPoint> points;   // the fine curve, 0 to 6 N
  std::vector<std::string> point_events;  // per point: its event's type, else empty
  std::vector<ForwardResult> ends;  // at 0, 1, ..., 6 N
  std::vector<std::string> step_events;  // per whole newton: the events since the previous one
  std::vector<int> step_branch;          // snaps so far
  std::vector<PathEvent> events;
  double small_load_slope = 0.0;    // displacement / force at the first point after 0 [m/N]
  double small_load_force = 0.0;    // its force [N]
};

std::string format(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

double displacement(const Direction& d, const Pose& pose, const Pose& pose0) {
  return d.sign * (pose(d.axis) - pose0(d.axis));
}

// Follows one curve; false with *why naming the solve that failed.
bool follow_curve(const std::shared_ptr<const Manipulator>& manipulator, const RedundancySet& set,
                  const Direction& dir, bool quick, Progress* progress, Curve* c, std::string* why) {
  const Pose pose0 = set.equilibrium.shape->pose;
  if (!set.equilibrium.analysis.has_compliance) {  // the sets are picked with one; checked, not assumed
    *why = "set " + set.name + " has no compliance at its unloaded equilibrium";
    return false;
  }
  c->compliance = dir.unit.dot(set.equilibrium.analysis.compliance * dir.unit);
  c->ends.push_back(set.equilibrium);
  c->step_events.push_back("");
  c->step_branch.push_back(0);
  PathPoint first;
  first.t = 0;
  first.load = Wrench::Zero();
  first.pose = pose0;
  first.stable = set.equilibrium.analysis.stable;
  first.stability_margin = set.equilibrium.analysis.stability_margin;
  c->points.push_back(first);
  c->point_events.push_back("");
  int branch = 0;
  for (int f = 1; f <= kMaxForce; ++f) {
    PathOptions opt;
    opt.steps = quick ? 4 : 10;  // nominal points per newton: a fine curve (0.1 N) and cheap in the tests
    // The first point at 0.02 N: the small-load slope there is the tangent
    // stiffness to about 0.1 % even on the softest curve (see the tests).
    if (f == 1) opt.initial_step = 0.02;
    const ForwardResult& start = c->ends.back();
    const PathResult r = follow_path(manipulator, start, set.inputs, double(f) * dir.unit, opt);
    if (progress) progress->tick();
    std::string events;
    for (const PathEvent& e : r.events) {
      if (e.type == PathEventType::kLimit) continue;
      c->events.push_back(e);
      const double force = dir.unit.dot(e.load);
      events += (events.empty() ? "" : "; ") + std::string(to_string(e.type)) + format(" at %.4g N", force);
    }
    if (!r.converged() || !r.end.has_equilibrium()) {
      std::ostringstream os;
      os << "set " << set.index << " (" << set.name << "), force along " << dir.name << ": follow_path from "
         << f - 1 << " N to " << f << " N did not reach the end: " << to_string(r.report.status) << " ("
         << r.message() << ")" << (events.empty() ? "" : "; events: " + events);
      *why = os.str();
      return false;
    }
    for (std::size_t i = 1; i < r.points.size(); ++i) {  // points[0] is the previous end
      PathPoint p = r.points[i];
      p.branch += branch;
      c->points.push_back(p);
      c->point_events.push_back(p.event >= 0 ? to_string(r.events[p.event].type) : "");
    }
    branch = c->points.back().branch;
    c->ends.push_back(r.end);
    c->step_events.push_back(events);
    c->step_branch.push_back(branch);
  }
  const PathPoint& p1 = c->points[1];
  c->small_load_force = dir.unit.dot(p1.load);
  c->small_load_slope = displacement(dir, p1.pose, pose0) / c->small_load_force;
  return true;
}

}  // namespace

ExperimentOutcome run_load_deflection(const ExperimentConfig& config) {
  ExperimentOutcome o;
  const RedundancySets sets = compute_redundancy_sets(config.model, config.progress);
  if (!sets.ok) {
    o.message = sets.message;
    return o;
  }
  const auto manipulator = make_manipulator(config.model);
  // Serial: the snaps' energy minimiser (ipopt by default) is not thread-safe,
  // and the six curves take well under a second each.
  std::vector<Curve> curves;
  if (config.progress) config.progress->start("load-deflection: continuation, 3 sets x 2 directions", 6 * kMaxForce);
  for (int k = 0; k < 3; ++k)
    for (int d = 0; d < 2; ++d) {
      Curve c;
      c.set = k, c.direction = d;
      std::string why;
      if (!follow_curve(manipulator, sets.sets[k], kDirections[d], config.quick, config.progress, &c, &why)) {
        if (config.progress) config.progress->finish();
        o.message = why;
        return o;
      }
      curves.push_back(std::move(c));
    }
  if (config.progress) config.progress->finish();
  o.ran = true;
  o.figures = {"load_deflection.png"};

  // deflection[k][d][f]: along the force, set k, direction d, f newtons [m].
  double deflection[3][2][kMaxForce + 1];
  CsvTable steps("load_deflection",
                 {{"set_index", "1", "1: stiff both ways, 2: soft both ways, 3: stiff along y and soft along x"},
                  {"set", "", "the set's name"},
                  {"direction", "", "+x: force to the right, -y: force downwards"},
                  {"force_N", "N", "magnitude of the force on the platform origin (world-fixed)"},
                  {"fx_N", "N", "its x component"},
                  {"fy_N", "N", "its y component"},
                  {"displacement_m", "m", "platform origin's displacement along the force from zero load"},
                  {"linear_displacement_m", "m", "C_ff * force: the zero-load compliance's prediction"},
                  {"x_m", "m", "platform x"},
                  {"y_m", "m", "platform y"},
                  {"phi_rad", "rad", "platform angle"},
                  {"stable", "1", "1 if the equilibrium is stable"},
                  {"stability_margin_Nm_per_rad", "N m/rad", "smallest eigenvalue of the reduced Hessians"},
                  {"branch", "1", "snaps since zero load"},
                  {"event", "", "folds and snaps since the previous newton, with their force"}});
  for (const Curve& c : curves) {
    const RedundancySet& s = sets.sets[c.set];
    const Direction& dir = kDirections[c.direction];
    const Pose pose0 = c.ends[0].shape->pose;
    for (int f = 0; f <= kMaxForce; ++f) {
      const ForwardResult& e = c.ends[f];
      const Pose& p = e.shape->pose;
      const Wrench load = double(f) * dir.unit;
      deflection[c.set][c.direction][f] = displacement(dir, p, pose0);
      steps.add({(long long)s.index, s.name, std::string(dir.name), double(f), load(0), load(1),
                 deflection[c.set][c.direction][f], c.compliance * f, p(0), p(1), p(2), (long long)e.analysis.stable,
                 e.analysis.stability_margin, (long long)c.step_branch[f], c.step_events[f]});
    }
  }
  CsvTable fine("load_deflection_curve",
                {{"set_index", "1", "the set (1, 2, 3)"},
                 {"set", "", "the set's name"},
                 {"direction", "", "+x or -y"},
                 {"force_N", "N", "magnitude of the force"},
                 {"displacement_m", "m", "displacement along the force from zero load"},
                 {"x_m", "m", "platform x"},
                 {"y_m", "m", "platform y"},
                 {"phi_rad", "rad", "platform angle"},
                 {"stable", "1", "1 if stable"},
                 {"branch", "1", "snaps since zero load (a snap's target starts the next branch)"},
                 {"event", "", "fold, branch_point or snap (the target of the snap) at this point, else empty"}});
  for (const Curve& c : curves) {
    const RedundancySet& s = sets.sets[c.set];
    const Direction& dir = kDirections[c.direction];
    const Pose pose0 = c.points[0].pose;
    for (std::size_t i = 0; i < c.points.size(); ++i) {
      const PathPoint& p = c.points[i];
      fine.add({(long long)s.index, s.name, std::string(dir.name), dir.unit.dot(p.load), displacement(dir, p.pose, pose0),
                p.pose(0), p.pose(1), p.pose(2), (long long)p.stable, (long long)p.branch, c.point_events[i]});
    }
  }
  o.tables.push_back(std::move(steps));
  o.tables.push_back(std::move(fine));

  // Claims: the paper's qualitative ordering, checked at every whole newton.
  // "Stiff" and "soft" compare a set with the sets of the other kind along
  // that direction (sets 1 and 3 are both stiff along y: which of them is
  // the stiffer is not a claim, it is printed).
  const auto d = [&](int set, int dir, int f) { return deflection[set - 1][dir][f]; };
  const auto at_every_load = [&](auto&& holds) {
    std::string fails;
    for (int f = 1; f <= kMaxForce; ++f)
      if (!holds(f)) fails += (fails.empty() ? "" : ", ") + std::to_string(f);
    return fails;
  };
  const auto mm = [](double m) { return 1e3 * m; };
  std::string snap_list;  // where a curve snapped: a failing comparison after it is the snap's
  for (const Curve& c : curves)
    for (const PathEvent& e : c.events)
      if (e.type == PathEventType::kSnap)
        snap_list += (snap_list.empty() ? "" : ", ") + std::string("set ") + std::to_string(c.set + 1) + " along " +
                     kDirections[c.direction].name + format(" at %.3g N", kDirections[c.direction].unit.dot(e.load));
  const auto numbers6 = [&](const std::string& fails) {
    std::string s = format("at 6 N, along +x: %.3g, %.3g, %.3g mm; ", mm(d(1, 0, 6)), mm(d(2, 0, 6)), mm(d(3, 0, 6))) +
                    format("along -y: %.3g, %.3g, %.3g mm (sets 1, 2, 3)", mm(d(1, 1, 6)), mm(d(2, 1, 6)),
                           mm(d(3, 1, 6)));
    return s + (fails.empty() ? "; holds at every load 1-6 N"
                              : "; fails at " + fails + " N" + (snap_list.empty() ? "" : " (snaps: " + snap_list + ")"));
  };
  {
    const std::string fails = at_every_load([&](int f) {
      return d(1, 0, f) < std::min(d(2, 0, f), d(3, 0, f)) && d(1, 1, f) < d(2, 1, f);
    });
    o.claims.push_back({"set 1 is stiff in both directions: along +x it deflects less than sets 2 and 3, along -y "
                        "less than set 2",
                        fails.empty(), numbers6(fails)});
  }
  {
    const std::string fails = at_every_load(
        [&](int f) { return d(3, 1, f) < d(2, 1, f) && d(3, 0, f) > d(1, 0, f) && d(3, 0, f) > d(3, 1, f); });
    o.claims.push_back({"set 3 is stiff along y and soft along x: along -y it deflects less than set 2, along +x more "
                        "than set 1, and more along +x than along -y",
                        fails.empty(), numbers6(fails)});
  }
  {
    const std::string fails = at_every_load(
        [&](int f) { return d(2, 0, f) > d(1, 0, f) && d(2, 1, f) > std::max(d(1, 1, f), d(3, 1, f)); });
    o.claims.push_back({"set 2 is soft in both directions: along +x it deflects more than set 1, along -y more than "
                        "sets 1 and 3",
                        fails.empty(), numbers6(fails)});
  }
  {
    // Not claims of the paper: the comparisons within a kind.
    const std::string fails = at_every_load([&](int f) { return d(1, 1, f) < d(3, 1, f); });
    o.claims.push_back({"of the two sets stiff along y, set 1 deflects less than set 3 along -y", fails.empty(),
                        format("along -y at 1 N: %.3g mm (set 1) vs %.3g mm (set 3); at 6 N: %.3g vs %.3g mm",
                               mm(d(1, 1, 1)), mm(d(3, 1, 1)), mm(d(1, 1, 6)), mm(d(3, 1, 6))) +
                            (fails.empty() ? "" : "; fails at " + fails + " N")});
  }
  {
    const std::string fails = at_every_load([&](int f) { return d(2, 0, f) > d(3, 0, f); });
    o.claims.push_back({"set 2 (soft both ways) also deflects more than set 3 along +x", fails.empty(),
                        format("along +x at 1 N: %.3g mm (set 2) vs %.3g mm (set 3); at 6 N: %.3g vs %.3g mm",
                               mm(d(2, 0, 1)), mm(d(3, 0, 1)), mm(d(2, 0, 6)), mm(d(3, 0, 6))) +
                            (fails.empty() ? "" : "; fails at " + fails + " N")});
  }
  {
    // Independent check: the continuation's slope at small load against the
    // analysis's compliance at zero load.
    double worst = 0;
    for (const Curve& c : curves) worst = std::max(worst, std::abs(c.small_load_slope / c.compliance - 1));
    o.claims.push_back({"the small-load slope of every curve equals the zero-load compliance C_xx or C_yy to 1 %",
                        worst <= 0.01, format("largest relative difference %.2g (first point at about 0.02 N)", worst)});
  }

  int snaps = 0;
  nlohmann::ordered_json curves_json = nlohmann::ordered_json::array();
  for (const Curve& c : curves) {
    nlohmann::ordered_json events = nlohmann::ordered_json::array();
    for (const PathEvent& e : c.events) {
      snaps += e.type == PathEventType::kSnap;
      events.push_back({{"type", to_string(e.type)},
                        {"force_N", kDirections[c.direction].unit.dot(e.load)},
                        {"displacement_m", displacement(kDirections[c.direction], e.pose, c.points[0].pose)},
                        {"message", e.message}});
    }
    std::vector<double> defl(deflection[c.set][c.direction], deflection[c.set][c.direction] + kMaxForce + 1);
    curves_json.push_back({{"set", c.set + 1},
                           {"name", sets.sets[c.set].name},
                           {"direction", kDirections[c.direction].name},
                           {"compliance_m_per_N", c.compliance},
                           {"deflection_m_at_0_to_6_N", defl},
                           {"small_load_slope_m_per_N", c.small_load_slope},
                           {"small_load_force_N", c.small_load_force},
                           {"points", c.points.size()},
                           {"events", events}});
  }
  o.summary["pose"] = {sets.pose(0), sets.pose(1), sets.pose(2)};
  o.summary["snaps"] = snaps;
  o.summary["curves"] = curves_json;

  o.table_lines.push_back("deflection along the force [mm] at 1..6 N");
  o.table_lines.push_back("set  name             force        1        2        3        4        5        6");
  for (const Curve& c : curves) {
    char buf[256];
    int n = std::snprintf(buf, sizeof buf, "%-4d %-15s  %-5s", c.set + 1, sets.sets[c.set].name.c_str(),
                          kDirections[c.direction].name);
    for (int f = 1; f <= kMaxForce; ++f)
      n += std::snprintf(buf + n, sizeof buf - n, " %8.3f", mm(deflection[c.set][c.direction][f]));
    o.table_lines.push_back(buf);
  }
  o.table_lines.push_back(std::to_string(snaps) + " snaps" + (snaps ? " (summary.json, curves[].events)" : ""));
  return o;
}

}  // namespace ppcm::experiments
