// Every equilibrium found at given inputs and load, stable and unstable: the
// working modes of docs/model.md §11 (`ppcm modes`).
//
// Algorithm (seeded starts, then deflation; Farrell, Birkisson & Funke 2015):
//   round 0   the continuation from the straight configuration of
//             solve_forward, once per bow pattern (8 sign patterns of a small
//             first-buckling-mode bow on the three strips; a path that
//             stalls is retried revolute-first, then prismatic-first, as in
//             solve_forward): every branch connected to the straight state
//             that way. Plus the caller's guessed states and poses.
//   round k   for every equilibrium first found in round k - 1 and each of
//             the 8 sign patterns s: the beam-theory shapes at its pose
//             (guess_state) with a bow of amplitude bow_angle and sign s_j
//             added to strip j, and its own joint angles with each strip's
//             first-mode component replaced by s_j max(|its component|,
//             bow_angle): each strip bowing either way (docs/model.md §11). Then
//             two sway starts: the beam-theory shapes at its pose shifted
//             by +-sway strip lengths along x (the strips' other buckling
//             mode). 18 starts per equilibrium; for an unstable one first
//             an energy descent from it (the backend with seek_stable)
//             along its critical mode, to the minimum it falls to, and one
//             more from 2 saddle - that minimum, for the other side (a
//             backend that does not seek stability, unlike `newton`,
//             returns the saddle: one start spent, nothing added).
//   every start is solved undeflated and, when the backend supports it and
//   use_deflation is set, deflated with every root found so far removed
//   (distance on the joint angles only: weight n, the segments per strip,
//   there, so that it is a change of curvature times strip length at every
//   n; 0 on the wrenches and the pose; power 2, shift 1). Rounds go on
//   until a round adds no new equilibrium, or max_rounds / max_starts /
//   time_limit_s is reached.
//   For a continuation start the deflated solve starts from that start's
//   first state: the beam-theory shapes at the straight pose with its bow,
//   at the asked inputs and load, undeflated too while no root is found
//   (where every path stalls, e.g. at a fold on the way to a loaded
//   target, it is where the search begins). Where round 0 still found
//   nothing, an energy descent (the backend with seek_stable) from the
//   last equilibrium of every path that stalled, as solve_forward's
//   fallback. With axial compliance the continuation runs with
//   inextensible strips and its end is then solved with the axial springs
//   (continuation.hpp: the straight, stretched branch is avoided).
// Every root is polished by an undeflated solve (its forward residual below
// the backend's tolerance, 1e-10 by default) and analysed with
// equilibrium_result(require_stable = false), so unstable equilibria stay in
// the list. Two states are the same equilibrium when their joint angles
// agree to duplicate_tolerance / segments (max-norm): see ModesOptions.
//
// The backend runs with seek_stable off (a saddle must stay a saddle).
//
// The list is what was found from these starts, not a proof that no other
// equilibrium exists; ModesResult::message says so. Measured (default model,
// n = 20, `newton`, one thread of the shared 2-core machine): 3 to 33 ms
// for 26 to 152 starts in an older run; in the latest, 9.7 ms and 124
// starts (6.4 ms and 116 before the descents from saddles) for 6
// equilibria at the mirror-symmetric inputs (-0.04, -0.3, 0, 0, 0.04,
// 0.3), benchmark modes/newton/20.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/core/manipulator.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {

struct ModesOptions {
  // A forward backend of the registry. Deflation needs one with
  // supports_deflation() (`newton`, `newton-dense`); with any other the
  // seeded starts alone are solved and the message says so.
  std::string solver = "newton";
  std::optional<ForwardBackendOptions> backend;  // empty: the registry's defaults for `solver`
  bool use_deflation = true;

  // Rounds of bow-flipped starts after round 0 (the continuations).
  int max_rounds = 4;
  // Starts in all (a continuation, a guess and a bow-flipped state count one
  // each; each start is one undeflated and, with deflation, one deflated
  // solve; an energy descent, from a saddle or a stalled path, counts one
  // and is solved undeflated only).
  int max_starts = 200;
  // Largest tangent-angle change [rad] along a strip of the first-mode bow
  // added in the bow-flipped starts (0.2 rad: a lateral bow of about L/20,
  // the size of the bows that a few mm of lowering forces on a strip).
  double bow_angle = 0.2;
  // Sideways offset of the sway starts, in strip lengths (0: none).
  double sway = 0.1;
  // Two states are one equilibrium when their joint angles agree to this
  // divided by the segments per strip n, max-norm: an amount of curvature
  // change times strip length [rad], so that it means the same at every n
  // (a joint spans 1/n of its strip; in rad per joint the two mirror-image
  // modes below merged from n = 640 on). A converged state has |r|_inf <=
  // 1e-10. At a regular equilibrium that fixes the joint angles to
  // ~|J^-1| 1e-10 (< 1e-8 rad per joint at n = 20), so 2e-5 would do; but
  // at a singular one (a fold, a bifurcation, the self-stressed straight
  // strips of docs/model.md §14) Newton may stop anywhere within
  // ~sqrt(1e-10) along the degenerate direction: at the straight home state
  // under a 15 N compressive load, Newton from nearby starts stopped at
  // states 2e-6 rad per joint (4e-5 here) from it at n = 20, each meeting
  // the tolerance. Distinct equilibria found differ by far more: 0.4 or
  // more on the tests' input sets, 0.04 for the two mirror-image modes only
  // 0.5 mm of outer-drive offset away from the symmetric bifurcation at
  // home. So 2e-4 (1e-5 rad per joint at n = 20) lies between. The wrenches
  // are left out on purpose: where a self-stress is possible they are not
  // unique while the shape is; the pose follows from the joint angles.
  double duplicate_tolerance = 2e-4;

  // Continuation from the straight configuration (as in ForwardSolveOptions).
  double initial_step = 0.1;
  double max_step = 0.1;
  double min_step = 1.0 / 4096;
  int max_steps = 400;

  // Extra starts of round 0: states in the forward layout (e.g. read back
  // from `forward --json`, --guess FILE) and guessed poses (beam-theory
  // shapes there).
  std::vector<Eigen::VectorXd> guess_states;
  std::vector<Pose> guess_poses;

  // Wall-clock budget [s]; 0: none. When reached no further start is begun,
  // the modes found so far are returned and time_limit_reached is set. It
  // is also every solve's deadline (the backend's own, if earlier, stays):
  // a start still running then ends without a root.
  double time_limit_s = 0.0;

  // False, with a reason naming the option, when they cannot be used.
  bool validate(std::string* why) const;
};

struct ModesResult {
  Inputs inputs = Inputs::Zero();
  Wrench load = Wrench::Zero();
  // Every distinct equilibrium found, each converged and analysed: stable
  // ones first, then by increasing energy (shape->energy, docs/model.md §11).
  // modes[i].report.status is kConverged for stable and unstable alike;
  // modes[i].analysis.stable tells them apart.
  std::vector<ForwardResult> modes;
  // How modes[i] was first found (same order as modes), e.g.
  // "continuation from the straight configuration, bow +1,-1,+1",
  // "deflated solve from mode 2 with its bows set to -1,+1,+1",
  // "beam-theory shapes at the pose of mode 1 swayed towards -x",
  // "guessed state 1". modes[i].report.message repeats it; its iterations
  // count the whole way there (a continuation's every step) and the polish.
  std::vector<std::string> found_by;
  // kConverged when at least one equilibrium was found; otherwise the status
  // of the last failed solve (e.g. kNoProgress: maybe no equilibrium
  // exists), and time_limit_reached tells whether the time limit cut the
  // search short.
  SolveStatus status = SolveStatus::kNumericalFailure;
  std::string solver;
  int starts_tried = 0;      // starts of every kind
  int deflated_solves = 0;   // of those, how many were also solved deflated
  int rounds = 0;            // rounds run, round 0 included
  bool deflation_used = false;      // false: the backend cannot deflate, or use_deflation was off
  bool time_limit_reached = false;
  double time_s = 0.0;
  // How many were found from how many starts, that the list is what was
  // found (not a proof that nothing else exists), and whether deflation was
  // used or not available.
  std::string message;

  bool found() const { return !modes.empty(); }
  int num_stable() const;
};

// Throws std::invalid_argument for an unknown solver, invalid options,
// non-finite inputs or load, or a guessed state of the wrong size. Inputs
// outside the limits are not refused here (the CLI checks them).
ModesResult find_modes(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs, const Wrench& load,
                       const ModesOptions& options);
ModesResult find_modes(const Model& model, const Inputs& inputs, const Wrench& load, const ModesOptions& options);

// The equilibrium with the bending signature `bending` (each +-1,
// docs/model.md §11) among those find_modes finds with options.solver: the stable one of
// least energy; with options.require_stable false, else an unstable one.
// None: the report is kInfeasible and names the signatures that were found.
// Throws as find_modes, and for a signature entry other than +-1.
ForwardResult solve_forward_with_bending(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs,
                                         const Wrench& load, const std::array<int, 3>& bending,
                                         const ForwardSolveOptions& options);

// True when a and b (forward layout of this model) are the same
// equilibrium: their joint angles differ by at most tolerance / segments,
// i.e. by `tolerance` rad of curvature times strip length
// (ModesOptions::duplicate_tolerance).
bool same_equilibrium(const Model& model, const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tolerance);

}  // namespace ppcm
