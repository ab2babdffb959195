// Quasi-static paths: pseudo-arclength continuation of the forward
// equilibrium (docs/model.md §5) from a known equilibrium along a straight segment
// in the inputs and/or the load, with its folds, branch points and the snaps
// at folds (docs/model.md §11). The library function behind `ppcm path`
// (docs/cli.md, `path --json`).
//
// The path. t in [0, 1] parametrises
//   u(t) = u0 + t (u1 - u0),   F(t) = F0 + t (F1 - F0),
// where (u0, F0) are the start's inputs and load. The curve followed is the
// set of (x, t) with r(x; u(t), F(t)) = 0, x the forward state (3n + 12
// unknowns; 6n + 12 with axial joints), continued in the arclength s of the
// metric
//   ds^2 = ( |D dx|^2 + dt^2 ) / 2,   D = c diag(1/scale),
// scale = sqrt(20 / n) rad for joints (n segments per strip: the joints
// then weigh as the strips' change of curvature times length, the same at
// every n, and as 1 rad per joint at the default n = 20; with 1 rad per
// joint their share of |D dx| fell as 1/sqrt(n)), L for the platform
// position, 1 rad for its angle, and 100 EI/L^2 for tip forces, 100 EI/L
// for their moments (the
// wrenches follow the geometry and weigh little: their internal, self-stress
// part can change by many EI/L^2 while the shape barely moves), with c
// chosen so that the start's tangent has |D dx/dt| = 1. So s is measured in
// "units of t where the path moves as at its start": a path whose state
// moves in proportion to t has s = t, and steps in s are steps in t there;
// where the state moves faster (approaching a fold, where x moves while t
// stalls) the same step in s is a smaller step in t. A path of `steps`
// steps at its start may therefore take several times more points.
//
// Algorithm. At each point (x_k, t_k) with unit tangent tau_k:
//  - tangent: tau solves [ J_x  r_t ; <tau_{k-1}, .> ] tau = (0, 1), with
//    r_t = J_u du + dr/dF dF (ForwardEquilibrium::load_jacobian), normalised
//    in the metric; the first one has dt = 1 as its border, so the path
//    starts towards increasing t;
//  - predictor: (x, t) + h tau_k;
//  - corrector: r = 0 together with the arclength equation
//    <tau_k, (x, t) - (x_k, t_k)> = h, by chord iterations on the bordered
//    Jacobian at the point (factored once for the tangent; the border row is
//    swapped by a rank-one update), switching to full Newton when the chord
//    iterations stall (residual not divided by 4), to |r|_inf <=
//    corrector_tolerance. The bordered Jacobian (3n + 13 unknowns) is never
//    formed: each limb's joints are eliminated by an O(n) substitution
//    (their block K_p - K_J is lower triangular with diagonal K_p > 0 and
//    semi-separable), leaving an equilibrated 13 x 13 LU on the wrenches,
//    pose and t; minimum-norm least squares where that is singular (then
//    the tangent is not unique). A point costs O(n), its stability analysis
//    too except where that falls back to its dense reference (nearly
//    straight strips), and so does the critical mode at a
//    fold; the snap's energy descent costs what its backend does (ipopt's
//    grows faster than n: seconds at n = 1000). Measured on the
//    development machine (2 shared cores), loading (-0.04, -0.3, 0, 0,
//    0.04, 0.3) from 0 to (0, -6 N, 0), 54 points with 3-4 corrector
//    iterations each, the stability analysis included: 0.07 ms per point at
//    n = 20, 1.1 ms at n = 1000, 6 ms at n = 5000;
//  - step control: a step is refused (and halved) when the corrector fails,
//    moves the point by more than the step itself, or turns the tangent by
//    more than max_turn; after an easy correction (at most 3 chord
//    iterations) the step grows by 1.5, up to max_step; after a hard one
//    (full Newton or more than 6 iterations) it shrinks by 0.7. Below
//    min_step the continuation has stalled;
//  - the last step lands on t = 1 exactly (t fixed instead of the arclength
//    equation) once the predictor would pass it;
//  - from a singular point (minimum-norm factor), where the tangent is not
//    the branch's, the corrector-distance and turn checks are skipped.
//  A singular start (parallel straight strips, where the tip wrenches are
//  not determined, e.g. home; or a bifurcation such as moving the outer
//  drives apart from home, docs/model.md §14) makes its first step to t = 1/steps
//  (or initial_step) in the natural parameter: damped Newton from the start
//  (as is, then with small bows of the strips to choose a side), else
//  solve_forward there from the start's pose, else solve_forward's
//  continuation from the straight configuration; the first result that is
//  stable (any, if the start is not) with the platform within 0.1 L of the
//  start's is kept and the continuation starts afresh from it. The message
//  says so: the branch chosen there is not the only one.
//
// Test functions, compared between consecutive points of one branch:
//  - the t-component of the tangent (dt/ds),
//  - stability (EquilibriumAnalysis::stable; its margin, the smallest
//    eigenvalue of the reduced Hessian, changes sign with it),
//  - the sign of det [ J_x  r_t ; tau^T ] (equilibrated LU), which is constant
//    through a fold (det J_x and dt/ds flip together) and flips at a simple
//    branch point.
// Events:
//  - fold: dt/ds changes sign (every fold met has dt/ds going from + to -:
//    a maximum of t). Located by a bracketing secant (Illinois) on dt/ds in
//    s; reported at the bracket end with the smaller |dt/ds|.
//  - branch_point: stability or the determinant's sign changes without a
//    fold. Located by the same secant on the stability margin (when
//    stability changes; the margin is continuous there) or by bisection on
//    the determinant's sign. The path goes on along the same branch (no
//    branch switching): after a branch point where it loses stability, the
//    points say stable = false.
//  Both are located to a bracket of width <= event_tolerance in s. At a fold
//  t is stationary in s, so the fold's t (and load, inputs) is exact to
//  O(curvature * event_tolerance^2) and its state to O(event_tolerance);
//  the stability margin there is zero to |d margin / ds| * event_tolerance.
//  - snap: at a fold (a maximum of t), a quasi-static ramp cannot go on:
//    t only increases physically. The platform snaps, at the fold's t, to
//    another stable equilibrium: it is searched by energy descent (the
//    `snap_solver` backend, an energy minimiser, then damped Newton) from
//    the fold state pushed along the critical mode by growing amounts and
//    with both signs, first towards where the path was heading (beyond the
//    unstable branch, where the energy falls). The critical mode is the
//    fold's tangent: dt/ds = 0 there, so its joints and pose are the null
//    vector of the reduced Hessian Z^T H Z (Z an orthonormal basis of the
//    closure's tangent space); no eigensolver is needed (the O(n)
//    eigenpair is off with axial compliance, e.g. 0.64 for -2e-8, as the
//    axial stiffness dwarfs the bending). The message gives the fold's
//    stability margin (zero to the bracket). The first result
//    that is an equilibrium at the fold's t to corrector_tolerance, is
//    stable (analysis recomputed), of lower potential energy than the fold
//    state (a snap starts at rest and loses energy: a higher minimum cannot
//    be reached), and differs from the fold state by more than
//    snap_min_distance (the largest change of a joint times the segments
//    per strip, i.e. of curvature times strip length [rad]; of the
//    platform position [strip lengths]; or of its angle [rad]) is taken.
//    The pushes are amounts of bending too (0.2, 1 and 4 rad of curvature
//    change times strip length), so that they mean the same at every n. The
//    continuation then restarts from it (a new branch, the tangent again
//    towards increasing t). The target is a local energy minimum at the
//    fold's inputs and load; which one, where several are reachable, is the
//    descent's choice (on the default model under a dead compressive load
//    it can be far away, e.g. the platform swung below the rails: the model
//    has no contact).
//  - limit: the end of what could be followed, at t < 1: the last
//    equilibrium reached when the continuation stalled (step below
//    min_step), the point budget (max_points) or the time limit ran out, or
//    a fold was reached with no stable equilibrium to snap to (or with
//    snap = false); then the limit event is at the fold. Always the last
//    event, and only when t = 1 was not reached.
//
// Points. points[0] is the start; then every accepted continuation point,
// every located event state (fold, branch point; their `event` says which),
// and after a snap the equilibrium snapped to (same t as the fold, next
// branch index). t is non-decreasing along the points (it repeats only at a
// snap, fold and target sharing the fold's t), and no point lies beyond a
// fold of its branch. The last point is at t = 1 exactly when the path
// converged.
//
// For the command line (docs/cli.md, `path --json`): status and message
// are report's (to_string(report.status); "time_limit" when
// time_limit_reached); each point gives t, inputs, load, pose, stable,
// stability_margin, bending, limb_order; each event type (to_string), t,
// inputs, load, pose, stability_margin; `end` is a ForwardResult like
// solve_forward's (empty unless converged). Exit 0 iff converged().
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/core/manipulator.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct PathOptions {
  // Nominal number of steps of a path that moves as at its start: the
  // default initial and maximum steps are 1/steps in s (see above).
  int steps = 50;
  double initial_step = 0.0;  // first step in s; 0: 1/steps
  double max_step = 0.0;      // largest step in s; 0: 1/steps
  double min_step = 1e-6;     // a step below this means the continuation stalled
  double corrector_tolerance = 1e-10;  // |r|_inf, the tolerance of every backend
  int max_corrector_iterations = 12;   // chord and Newton iterations per step, in all
  double max_turn = 0.5;               // largest angle [rad] between consecutive tangents
  double event_tolerance = 1e-7;       // events located to a bracket this wide in s
  int max_points = 5000;               // at most this many points (>= 3), events' states included
  double time_limit_s = 0.0;           // wall-clock budget, 0: none
  bool detect_branch_points = true;
  bool snap = true;                    // false: a fold ends the path (limit event)
  std::string snap_solver = default_snap_backend();  // energy minimiser for the snap (registry name)
  double snap_min_distance = 1e-2;     // a snap target closer to the fold state (see above) is the fold state

  // False, with a reason naming the option and its value, when they cannot
  // be used (e.g. "steps must be >= 1 (got 0)").
  bool validate(std::string* why) const;
};

enum class PathEventType { kFold, kBranchPoint, kSnap, kLimit };
// "fold", "branch_point", "snap", "limit" (docs/cli.md).
const char* to_string(PathEventType type);

struct PathEvent {
  PathEventType type = PathEventType::kLimit;
  double t = 0.0;
  double s = 0.0;  // arclength of the state (see above); restarts at a snap's target
  Inputs inputs = Inputs::Zero();
  Wrench load = Wrench::Zero();
  // The equilibrium of the event: the located fold or branch point; for a
  // snap, the equilibrium snapped TO (from_pose: the fold it left); for a
  // limit, the last equilibrium reached.
  Pose pose = Pose::Zero();
  double stability_margin = 0.0;
  Eigen::VectorXd state;  // forward layout
  Pose from_pose = Pose::Zero();  // snap only: the fold state's pose
  double energy_change = 0.0;     // snap only: V(target) - V(fold) [J], negative
  std::string message;            // what happened, for people
};

struct PathPoint {
  double t = 0.0;
  double s = 0.0;   // arclength on its branch
  int branch = 0;   // 0 before the first snap, +1 after each
  int event = -1;   // index in PathResult::events of the event at this point, else -1
  Inputs inputs = Inputs::Zero();
  Wrench load = Wrench::Zero();
  Pose pose = Pose::Zero();
  bool stable = false;
  double stability_margin = 0.0;
  std::array<int, kNumLimbs> bending{};  // docs/model.md §11
  std::string limb_order;                // e.g. "1-2-3"
  double energy = 0.0;                   // V [J]
  double dt_ds = 0.0;                    // t-component of the unit tangent
  Eigen::VectorXd state;                 // forward layout
};

struct PathResult {
  // kConverged: t = 1 was reached (snaps included). Otherwise: kNoProgress
  // (stalled, or a fold with no stable target / snap disabled),
  // kIterationLimit (max_points or the time limit); a limit event then ends
  // `events`. If the start itself cannot be used (not an equilibrium at
  // (u0, F0) even after 20 Newton iterations: kNoProgress; its tangent
  // cannot be computed: kNumericalFailure), points and events are empty.
  // message says what happened; iterations: corrector iterations in all;
  // residual_inf: of the last point; time_s: the whole call.
  SolveReport report;
  std::vector<PathPoint> points;
  std::vector<PathEvent> events;
  // The equilibrium at t = 1, analysed as solve_forward's (require_stable:
  // status kConverged or kUnstable) when the path converged; otherwise no
  // equilibrium (has_equilibrium() false) and the path's status and message.
  ForwardResult end;
  int steps_refused = 0;        // continuation steps refused and halved
  bool time_limit_reached = false;

  bool converged() const { return report.converged(); }
  const std::string& message() const { return report.message; }
};

// Follows the path from `start`, an equilibrium at (start.inputs,
// start.load) (e.g. from solve_forward; its state is polished to the
// corrector tolerance if needed), to (u1, F1). Throws std::invalid_argument
// for invalid options (the validate() message), a start without an
// equilibrium or of another model's size, non-finite u1 or F1, or an unknown
// snap_solver. The inputs along the segment are not checked against the
// limits: the limits are a box, so checking u0 and u1 (the caller's job, as
// for solve_forward) covers the whole path.
PathResult follow_path(std::shared_ptr<const Manipulator> manipulator, const ForwardResult& start, const Inputs& u1,
                       const Wrench& F1, const PathOptions& options);

}  // namespace ppcm
