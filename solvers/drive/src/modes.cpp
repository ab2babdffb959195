#include "ppcm/solvers/modes.hpp"

#include "continuation.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/start_guess.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {

bool ModesOptions::validate(std::string* why) const {
  std::ostringstream os;
  if (max_rounds < 0) os << "max_rounds must be >= 0 (got " << max_rounds << ")";
  else if (max_starts < 1) os << "max_starts must be >= 1 (got " << max_starts << ")";
  else if (!(bow_angle > 0 && bow_angle < M_PI)) os << "bow_angle must be in (0, pi) rad (got " << bow_angle << ")";
  else if (!(duplicate_tolerance > 0 && std::isfinite(duplicate_tolerance)))
    os << "duplicate_tolerance must be > 0 (got " << duplicate_tolerance << ")";
  else if (!(initial_step > 0 && initial_step <= 1)) os << "initial_step must be in (0, 1] (got " << initial_step << ")";
  else if (!(min_step > 0 && min_step <= initial_step)) os << "min_step must be in (0, initial_step] (got " << min_step << ")";
  else if (!(max_step >= initial_step && max_step <= 1)) os << "max_step must be in [initial_step, 1] (got " << max_step << ")";
  else if (max_steps < 1) os << "max_steps must be >= 1 (got " << max_steps << ")";
  else if (!(sway >= 0 && sway < 1)) os << "sway must be in [0, 1) strip lengths (got " << sway << ")";
  else if (!(time_limit_s >= 0 && std::isfinite(time_limit_s))) os << "time_limit_s must be >= 0 (got " << time_limit_s << ")";
  else if (backend && !backend->validate(why)) return false;
  else {
    for (size_t i = 0; i < guess_states.size() && os.str().empty(); ++i)
      if (!guess_states[i].allFinite()) os << "guessed state " << i + 1 << " is not finite";
    for (size_t i = 0; i < guess_poses.size() && os.str().empty(); ++i)
      if (!guess_poses[i].allFinite()) os << "guessed pose " << i + 1 << " is not finite";
  }
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

int ModesResult::num_stable() const {
  return static_cast<int>(std::count_if(modes.begin(), modes.end(),
                                        [](const ForwardResult& r) { return r.analysis.stable; }));
}

bool same_equilibrium(const Model& model, const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tolerance) {
  const int m = 3 * model.passive_joints_per_limb();  // theta_1..3 are the first unknowns
  return (a.head(m) - b.head(m)).lpNorm<Eigen::Infinity>() * model.discretization.segments <= tolerance;
}

namespace {

using Clock = std::chrono::steady_clock;
using Signs = std::array<int, 3>;

std::string signs_text(const Signs& s) {
  std::ostringstream os;
  for (int j = 0; j < 3; ++j) os << (j ? "," : "") << (s[j] > 0 ? "+1" : s[j] < 0 ? "-1" : "0");
  return os.str();
}

// The first buckling mode of a fixed-guided strip without sway, as joint
// angles: curvature ~ cos(2 pi s / L), which bows the strip sideways and
// leaves its tip pose almost where it was (to first order exactly).
Eigen::VectorXd first_mode(int n) {
  Eigen::VectorXd phi(n);
  for (int i = 0; i < n; ++i) phi(i) = std::cos(2 * M_PI * (i + 0.5) / n);
  return phi;
}

// Each strip's first-mode component c_j of x replaced by
// signs[j] * max(|c_j|, amplitude): the strip bowing to the chosen side by
// at least `amplitude`, the rest of its shape kept.
Eigen::VectorXd flip_bows(const ForwardEquilibrium& problem, const Eigen::VectorXd& x, const Signs& signs,
                          double amplitude) {
  const Discretization& d = problem.model().discretization;
  const Eigen::VectorXd phi = first_mode(d.segments);
  Eigen::VectorXd y = x;
  for (int j = 0; j < kNumLimbs; ++j) {
    double c = 0;
    for (int i = 0; i < d.segments; ++i) c += x(problem.layout().theta(j) + passive_revolute_index(d, i)) * phi(i);
    c /= phi.squaredNorm();
    const double target = signs[j] * std::max(std::abs(c), amplitude);
    for (int i = 0; i < d.segments; ++i)
      y(problem.layout().theta(j) + passive_revolute_index(d, i)) += (target - c) * phi(i);
  }
  return y;
}

enum class StartKind {
  kContinuation,
  kStraightBeam,  // beam-theory shapes at the straight pose, with a bow
  kStallDescent,  // energy descent from where a continuation stalled
  kGuessState,
  kGuessPose,
  kFlipBeam,
  kFlipState,
  kSway,
  kDescent
};

struct Origin {
  StartKind kind = StartKind::kContinuation;
  Signs signs{1, 1, 1};
  int path = 0;      // continuation: 0 direct, 1 revolute first, 2 prismatic first
  int index = 0;     // guess: its index; flip: the discovery index of the parent root
  bool deflated = false;
};

struct Root {
  Eigen::VectorXd state;
  SolveReport report;
  Origin origin;
  int continuation_steps = 0;
  // Once computed (a frontier root's stability), kept for its result.
  std::optional<EquilibriumAnalysis> analysis;
};

class ModeSearch {
 public:
  // descender: the same backend with seek_stable (null: no descents).
  ModeSearch(ForwardBackend& backend, ForwardBackend* descender, const ForwardEquilibrium& problem,
             const ModesOptions& opt, bool deflate, Clock::time_point t0)
      : backend_(backend), descender_(descender), problem_(problem), opt_(opt), deflate_(deflate), t0_(t0) {
    const ForwardLayout& L = problem.layout();
    deflation_.weights = Eigen::VectorXd::Zero(L.size());
    // Joint angles only, weighted by the segments per strip n: |d|_W^2 =
    // sum over the joints of n dtheta^2 = sum over the strips of the mean
    // over their joints of (n dtheta)^2, the squared change of curvature
    // times strip length [rad^2]: the same for the same shapes at every n.
    // With weight 1 per joint the distance between two shapes fell as
    // 1/sqrt(n), and 1/|d|^2 (against the shift of 1) kept the deflation
    // on far from every root: 4 equilibria instead of 6 at the docs'
    // example at n = 20, and counts changing with n.
    deflation_.weights.head(3 * L.np).setConstant(problem.model().discretization.segments);
    deflation_.power = 2.0;
    deflation_.shift = 1.0;
  }

  // Whether another start may begin (count and time budget).
  bool may_start() {
    if (starts_ >= opt_.max_starts) {
      start_limit_ = true;
      return false;
    }
    if (opt_.time_limit_s > 0 && elapsed() >= opt_.time_limit_s) {
      time_limit_ = true;
      return false;
    }
    return true;
  }

  // A continuation from the straight configuration with bow `signs`; the
  // paths in solve_forward's order, skipping those that stalled before.
  void continuation(const StraightConfiguration& start, const std::vector<std::vector<Inputs>>& paths,
                    const Signs& signs, std::vector<bool>* stalled) {
    ++starts_;
    drive_detail::PathOutcome out;
    const drive_detail::ContinuationSteps continuation_steps{opt_.initial_step, opt_.max_step, opt_.min_step,
                                                             opt_.max_steps};
    int p = 0;
    int steps = 0;
    for (; p < static_cast<int>(paths.size()); ++p) {
      if ((*stalled)[p]) continue;
      out = drive_detail::continue_from_straight(backend_, problem_, start, paths[p], signs, continuation_steps);
      steps += out.steps;
      if (out.report.converged()) break;
      // A path that stalls stalls for every bow: the bow is tiny. (A failed
      // polish with the axial springs is no stall of the path.)
      if (!out.polish_failed) {
        (*stalled)[p] = true;
        stalls_.push_back({{StartKind::kStallDescent, signs, p, 0, false}, out.state});
      }
      note_failure(out.report);
    }
    if (out.report.converged()) {
      out.report.iterations = out.iterations;
      add_root(out.state, out.report, {StartKind::kContinuation, signs, p, 0, false}, steps);
    }
    // The cold start at the asked inputs and load that corresponds to this
    // path: beam-theory shapes at the straight pose with the same small bow.
    // Deflated; undeflated too while nothing is found (e.g. every path
    // stalled at a fold on the way).
    Eigen::VectorXd x0 = guess_state(problem_, start.pose);
    add_bow(problem_, signs, &x0, 0.02);
    const Origin beam{StartKind::kStraightBeam, signs, 0, 0, false};
    if (roots_.empty()) solve_from(x0, beam);
    else deflated_solve(x0, beam);
  }

  // One start: an undeflated solve, then a deflated one from the same state.
  void start(const Eigen::VectorXd& x0, const Origin& origin) {
    ++starts_;
    solve_from(x0, origin);
  }

  // An energy descent from a saddle along its critical mode, to the minimum
  // it falls to: under a heavy load the only stable equilibria can lie far
  // from every seed (the platform turned over), while the saddles are found.
  // The descent takes the first downhill side of the mode; the other side
  // is tried from the saddle's reflection of the minimum found,
  // 2 saddle - minimum (the mirror image of it where the saddle is
  // symmetric: at home under a compressive load, the platform turned over
  // the other way).
  void descent(const Eigen::VectorXd& saddle, const Origin& origin) {
    if (!descender_) return;
    Eigen::VectorXd x = saddle;
    if (!descend(&x, origin)) return;
    if (same_equilibrium(problem_.model(), x, saddle, opt_.duplicate_tolerance) || !may_start()) return;
    Eigen::VectorXd y = 2 * saddle - x;
    descend(&y, origin);
  }

  // Where nothing was found yet: an energy descent (the descender) from
  // the last equilibrium of every path that stalled, at the asked inputs
  // and load, as solve_forward does when its paths stall (at a fold on
  // the way: the stable state beyond can be far, the platform turned over).
  void descend_from_stalls() {
    if (!descender_ || !roots_.empty()) return;
    for (const auto& [origin, state] : stalls_) {
      if (!may_start()) return;
      Eigen::VectorXd x = state;
      descend(&x, origin);
    }
  }

  const std::vector<Root>& roots() const { return roots_; }
  // Root k's analysis, computed on first use.
  const EquilibriumAnalysis& analysis_of(size_t k) {
    Root& r = roots_[k];
    if (!r.analysis) r.analysis = analyze_forward_state(problem_, r.state);
    return *r.analysis;
  }
  int starts() const { return starts_; }
  int deflated_solves() const { return deflated_; }
  bool time_limit_reached() const { return time_limit_; }
  bool start_limit_reached() const { return start_limit_; }
  const SolveReport& last_failure() const { return last_failure_; }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

 private:
  // One start: the descender from *x (left at its end); the root kept
  // where it converged.
  bool descend(Eigen::VectorXd* x, const Origin& origin) {
    ++starts_;
    const SolveReport rep = descender_->solve(problem_, x);
    if (!rep.converged()) {
      note_failure(rep);
      return false;
    }
    add_root(*x, rep, origin, 0);
    return true;
  }

  // An undeflated solve, then a deflated one from the same state.
  void solve_from(const Eigen::VectorXd& x0, const Origin& origin) {
    Eigen::VectorXd x = x0;
    SolveReport rep = backend_.solve(problem_, &x);
    if (rep.converged()) add_root(x, rep, origin, 0);
    else note_failure(rep);
    deflated_solve(x0, origin);
  }

  void deflated_solve(const Eigen::VectorXd& x0, Origin origin) {
    if (!deflate_ || deflation_.roots.empty()) return;
    ++deflated_;
    origin.deflated = true;
    Eigen::VectorXd x = x0;
    SolveReport rep = backend_.solve_deflated(problem_, deflation_, &x);
    if (rep.converged()) add_root(x, rep, origin, 0);
    else note_failure(rep);
  }

  // Polishes x undeflated, and keeps it when it is no duplicate.
  void add_root(Eigen::VectorXd x, SolveReport found, const Origin& origin, int continuation_steps) {
    SolveReport polish = backend_.solve(problem_, &x);
    if (!polish.converged()) {
      note_failure(polish);
      return;
    }
    for (const Root& r : roots_)
      if (same_equilibrium(problem_.model(), r.state, x, opt_.duplicate_tolerance)) return;
    polish.iterations += found.iterations;
    polish.time_s += found.time_s;
    roots_.push_back({x, polish, origin, continuation_steps, std::nullopt});
    deflation_.roots.push_back(x);
  }

  void note_failure(const SolveReport& rep) { last_failure_ = rep; }

  ForwardBackend& backend_;
  ForwardBackend* descender_;
  const ForwardEquilibrium& problem_;
  const ModesOptions& opt_;
  bool deflate_;
  Clock::time_point t0_;
  Deflation deflation_;
  std::vector<Root> roots_;
  std::vector<std::pair<Origin, Eigen::VectorXd>> stalls_;  // one per path that stalled
  SolveReport last_failure_;
  int starts_ = 0, deflated_ = 0;
  bool time_limit_ = false, start_limit_ = false;
};

std::string describe_origin(const Origin& o, const std::vector<int>& position_of_root) {
  static const char* kPaths[] = {"", ", revolute inputs first", ", prismatic inputs first"};
  std::ostringstream os;
  if (o.deflated) os << "deflated solve from ";
  switch (o.kind) {
    case StartKind::kContinuation:
      os << "continuation from the straight configuration, bow " << signs_text(o.signs) << kPaths[o.path];
      break;
    case StartKind::kStraightBeam:
      os << "the beam-theory shapes at the straight pose with bow " << signs_text(o.signs);
      break;
    case StartKind::kStallDescent:
      os << "energy descent from where the continuation from the straight configuration stalled, bow "
         << signs_text(o.signs) << kPaths[o.path];
      break;
    case StartKind::kGuessState: os << "guessed state " << o.index + 1; break;
    case StartKind::kGuessPose: os << "beam-theory shapes at guessed pose " << o.index + 1; break;
    case StartKind::kFlipBeam:
      os << "beam-theory shapes at the pose of mode " << position_of_root[o.index] + 1 << " with bows "
         << signs_text(o.signs);
      break;
    case StartKind::kFlipState:
      os << "mode " << position_of_root[o.index] + 1 << " with its bows set to " << signs_text(o.signs);
      break;
    case StartKind::kDescent:
      os << "energy descent from mode " << position_of_root[o.index] + 1 << " (a saddle) along its critical mode";
      break;
    case StartKind::kSway:
      os << "beam-theory shapes at the pose of mode " << position_of_root[o.index] + 1 << " swayed towards "
         << (o.signs[0] > 0 ? "+x" : "-x");
      break;
  }
  return os.str();
}

}  // namespace

ModesResult find_modes(const Model& model, const Inputs& inputs, const Wrench& load, const ModesOptions& options) {
  return find_modes(make_manipulator(model), inputs, load, options);
}

ModesResult find_modes(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs, const Wrench& load,
                       const ModesOptions& opt) {
  const auto t0 = Clock::now();
  std::string why;
  if (!opt.validate(&why)) throw std::invalid_argument(why);
  if (!inputs.allFinite()) throw std::invalid_argument("the inputs are not finite");
  if (!load.allFinite()) throw std::invalid_argument("the load is not finite");
  // Every root is wanted, stable or not: a backend that would descend from a
  // saddle to a stable equilibrium (seek_stable) must not, here.
  ForwardBackendOptions backend_options = opt.backend ? *opt.backend : forward_backend(opt.solver).defaults;
  backend_options.seek_stable = false;
  // The time limit binds every solve, not only the choice of the next
  // start: one continuation or descent at thousands of segments can take
  // longer than the whole budget.
  if (opt.time_limit_s > 0) {
    Deadline limit;  // on the same clock as may_start's budget, from t0
    limit.at = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.time_limit_s));
    if (limit.at < backend_options.deadline.at) backend_options.deadline = limit;
  }
  std::unique_ptr<ForwardBackend> backend = make_forward_backend(opt.solver, backend_options);
  // And the same backend descending from a saddle, for the descent starts.
  backend_options.seek_stable = true;
  std::unique_ptr<ForwardBackend> descender = make_forward_backend(opt.solver, backend_options);
  const Model& model = manipulator->model;
  ForwardEquilibrium problem(manipulator, inputs, load);
  for (size_t i = 0; i < opt.guess_states.size(); ++i)
    if (opt.guess_states[i].size() != problem.layout().size()) {
      std::ostringstream os;
      os << "guessed state " << i + 1 << " has " << opt.guess_states[i].size()
         << " unknowns, this model's forward problem " << problem.layout().size()
         << " (another number of segments or axial joints?)";
      throw std::invalid_argument(os.str());
    }

  ModesResult result;
  result.inputs = inputs;
  result.load = load;
  result.solver = backend->name();
  result.deflation_used = opt.use_deflation && backend->supports_deflation();
  ModeSearch search(*backend, descender.get(), problem, opt, result.deflation_used, t0);

  // Round 0: continuations from the straight configuration, then the guesses.
  std::string continuation_note;
  try {
    const StraightConfiguration start = straight_configuration(model);
    const std::vector<std::vector<Inputs>> paths = drive_detail::continuation_paths(start, inputs);
    std::vector<bool> stalled(paths.size(), false);
    for (const Signs& bow : kBowPatterns) {
      if (!search.may_start()) break;
      search.continuation(start, paths, bow, &stalled);
    }
  } catch (const std::exception& e) {
    continuation_note = std::string("; no continuation from a straight configuration: ") + e.what();
  }
  for (size_t i = 0; i < opt.guess_states.size() && search.may_start(); ++i)
    search.start(opt.guess_states[i], {StartKind::kGuessState, {1, 1, 1}, 0, static_cast<int>(i), false});
  for (size_t i = 0; i < opt.guess_poses.size() && search.may_start(); ++i)
    search.start(guess_state(problem, opt.guess_poses[i]),
                 {StartKind::kGuessPose, {1, 1, 1}, 0, static_cast<int>(i), false});
  search.descend_from_stalls();
  result.rounds = 1;

  // Rounds of bow-flipped starts from the roots new in the previous round.
  const double amplitude = opt.bow_angle * 2 * M_PI / model.discretization.segments;
  size_t frontier_begin = 0;
  bool exhausted = false;
  for (int round = 1; round <= opt.max_rounds; ++round) {
    const size_t frontier_end = search.roots().size();
    if (frontier_end == frontier_begin) {
      exhausted = true;  // the last round added nothing
      break;
    }
    for (size_t k = frontier_begin; k < frontier_end && search.may_start(); ++k) {
      const Eigen::VectorXd root = search.roots()[k].state;  // copy: roots() grows
      const Pose pose = root.segment<3>(problem.layout().pose());
      if (!search.analysis_of(k).stable)
        search.descent(root, {StartKind::kDescent, {1, 1, 1}, 0, static_cast<int>(k), false});
      if (!search.may_start()) break;
      for (const Signs& s : kBowPatterns) {
        if (!search.may_start()) break;
        Eigen::VectorXd x0 = guess_state(problem, pose);
        add_bow(problem, s, &x0, amplitude * problem.model().discretization.segments);
        search.start(x0, {StartKind::kFlipBeam, s, 0, static_cast<int>(k), false});
        if (!search.may_start()) break;
        const Eigen::VectorXd y0 = flip_bows(problem, root, s, amplitude);
        search.start(y0, {StartKind::kFlipState, s, 0, static_cast<int>(k), false});
      }
      // Sway starts: the platform shifted sideways (all three strips in the
      // sway mode of a fixed-guided strip, the other way a strip buckles).
      for (int side : {1, -1}) {
        if (opt.sway <= 0 || !search.may_start()) break;
        Pose p = pose;
        p(0) += side * opt.sway * manipulator->characteristic_length;
        search.start(guess_state(problem, p), {StartKind::kSway, {side, side, side}, 0, static_cast<int>(k), false});
      }
    }
    frontier_begin = frontier_end;
    result.rounds = round + 1;
    if (!search.may_start()) break;
  }
  if (!exhausted && search.roots().size() == frontier_begin && !search.time_limit_reached() &&
      !search.start_limit_reached())
    exhausted = true;

  // Analyse, order (stable first, then by energy), describe.
  const std::vector<Root>& roots = search.roots();
  std::vector<ForwardResult> analysed;
  analysed.reserve(roots.size());
  for (const Root& r : roots) {
    analysed.push_back(equilibrium_result(problem, r.state, r.report, false, r.analysis ? &*r.analysis : nullptr));
    analysed.back().continuation_steps = r.continuation_steps;
  }
  std::vector<int> order(roots.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    if (analysed[a].analysis.stable != analysed[b].analysis.stable) return analysed[a].analysis.stable;
    return analysed[a].shape->energy < analysed[b].shape->energy;
  });
  std::vector<int> position(roots.size());
  for (size_t i = 0; i < order.size(); ++i) position[order[i]] = static_cast<int>(i);
  for (int k : order) {
    result.found_by.push_back(describe_origin(roots[k].origin, position));
    ForwardResult& m = analysed[k];
    std::ostringstream msg;
    msg << "converged, found by " << result.found_by.back() << " (" << m.report.iterations
        << " iterations in all); |r|_inf = " << m.report.residual_inf;
    m.report.message = msg.str();
    result.modes.push_back(std::move(m));
  }

  result.starts_tried = search.starts();
  result.deflated_solves = search.deflated_solves();
  result.time_limit_reached = search.time_limit_reached();
  result.time_s = search.elapsed();
  result.status = result.found() ? SolveStatus::kConverged : search.last_failure().status;
  if (!result.found() && result.status == SolveStatus::kConverged) result.status = SolveStatus::kNoProgress;
  // Nothing found and the limit reached: that is why (also where no solve
  // had even begun, and last_failure() is an empty report).
  if (!result.found() && result.time_limit_reached) result.status = SolveStatus::kTimeLimit;

  std::ostringstream os;
  const int stable = result.num_stable();
  os << "found " << result.modes.size() << " equilibri" << (result.modes.size() == 1 ? "um" : "a") << " ("
     << stable << " stable, " << result.modes.size() - stable << " unstable) from " << result.starts_tried
     << " starts in " << result.rounds << " round" << (result.rounds == 1 ? "" : "s");
  if (result.deflation_used)
    os << ", each start also solved with every equilibrium found so far deflated (" << result.deflated_solves
       << " deflated solves)";
  else if (!opt.use_deflation)
    os << "; deflation was switched off: seeded starts only";
  else
    os << "; deflation was not available with the `" << result.solver << "` backend: seeded starts only";
  if (result.time_limit_reached) os << "; stopped at the time limit of " << opt.time_limit_s << " s";
  else if (search.start_limit_reached()) os << "; stopped at the limit of " << opt.max_starts << " starts";
  else if (opt.max_rounds == 0) os << "; no rounds of bow-flipped starts (max_rounds = 0)";
  else if (!exhausted) os << "; stopped after " << opt.max_rounds << " rounds of bow-flipped starts, the last still finding new equilibria";
  else os << "; the last round found no new equilibrium";
  os << continuation_note;
  if (!result.found() && !search.last_failure().message.empty()) os << " (last solve: " << search.last_failure().message << ")";
  os << ". This is the list of what was found, not a proof that no other equilibrium exists.";
  result.message = os.str();
  return result;
}

ForwardResult solve_forward_with_bending(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs,
                                         const Wrench& load, const std::array<int, 3>& bending,
                                         const ForwardSolveOptions& options) {
  for (int b : bending)
    if (b != 1 && b != -1) throw std::invalid_argument("a bending signature has entries +1 or -1 (got " + std::to_string(b) + ")");
  ModesOptions m;
  m.solver = options.solver;
  m.backend = options.backend;
  if (options.guess_state) m.guess_states.push_back(*options.guess_state);
  if (options.guess_pose) m.guess_poses.push_back(*options.guess_pose);
  const ModesResult found = find_modes(std::move(manipulator), inputs, load, m);
  // modes are ordered stable first, then by energy: the first match is the one.
  for (const ForwardResult& mode : found.modes) {
    if (mode.shape->bending != bending) continue;
    if (options.require_stable && !mode.analysis.stable) break;
    ForwardResult r = mode;
    std::ostringstream os;
    os << "the " << (mode.analysis.stable ? "stable" : "unstable") << " equilibrium with bending "
       << signs_text(bending) << " of least energy among " << found.modes.size() << " found (" << found.message << ")";
    r.report.message = os.str();
    r.report.time_s = found.time_s;
    return r;
  }
  ForwardResult r;
  r.inputs = inputs;
  r.load = load;
  r.report.solver = found.solver;
  r.report.status = SolveStatus::kInfeasible;
  std::ostringstream os;
  os << "no " << (options.require_stable ? "stable " : "") << "equilibrium with bending " << signs_text(bending)
     << " was found; the bendings found:";
  for (const ForwardResult& mode : found.modes)
    os << " " << signs_text(mode.shape->bending) << (mode.analysis.stable ? " (stable)" : " (unstable)");
  if (found.modes.empty()) os << " none";
  os << " (" << found.message << ")";
  r.report.message = os.str();
  r.report.time_s = found.time_s;
  return r;
}

}  // namespace ppcm
