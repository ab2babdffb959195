// Pseudo-arclength continuation along an input / load segment: see
// solvers/drive/include/ppcm/solvers/path.hpp for what is computed.
#include "ppcm/solvers/path.hpp"

#include "bordered_factor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/equilibrium_shape.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {

bool PathOptions::validate(std::string* why) const {
  std::ostringstream os;
  auto finite = [](double v) { return std::isfinite(v); };
  if (steps < 1) os << "steps must be >= 1 (got " << steps << ")";
  else if (!finite(initial_step) || initial_step < 0)
    os << "initial_step must be >= 0 (0: 1/steps) (got " << initial_step << ")";
  else if (!finite(max_step) || max_step < 0) os << "max_step must be >= 0 (0: 1/steps) (got " << max_step << ")";
  else if (!finite(min_step) || min_step <= 0) os << "min_step must be > 0 (got " << min_step << ")";
  else if (!(corrector_tolerance > 0 && corrector_tolerance < 1))
    os << "corrector_tolerance must be in (0, 1) (got " << corrector_tolerance << ")";
  else if (max_corrector_iterations < 1)
    os << "max_corrector_iterations must be >= 1 (got " << max_corrector_iterations << ")";
  else if (!(max_turn > 0 && max_turn < M_PI / 2)) os << "max_turn must be in (0, pi/2) rad (got " << max_turn << ")";
  else if (!(event_tolerance > 0 && finite(event_tolerance)))
    os << "event_tolerance must be > 0 (got " << event_tolerance << ")";
  else if (max_points < 3) os << "max_points must be >= 3 (got " << max_points << ")";
  else if (!finite(time_limit_s) || time_limit_s < 0) os << "time_limit_s must be >= 0 (0: none) (got " << time_limit_s << ")";
  else if (!(snap_min_distance > 0 && finite(snap_min_distance)))
    os << "snap_min_distance must be > 0 (got " << snap_min_distance << ")";
  else if (snap_solver.empty()) os << "snap_solver must name a forward backend (got an empty name)";
  else {
    const double h0 = initial_step > 0 ? initial_step : 1.0 / steps;
    const double hmax = max_step > 0 ? max_step : 1.0 / steps;
    if (min_step > h0) os << "min_step must not exceed the initial step " << h0 << " (got " << min_step << ")";
    else if (hmax < h0) os << "max_step must be >= the initial step " << h0 << " (got " << hmax << ")";
    else if (event_tolerance >= h0)
      os << "event_tolerance must be below the initial step " << h0 << " (got " << event_tolerance << ")";
  }
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

const char* to_string(PathEventType type) {
  switch (type) {
    case PathEventType::kFold: return "fold";
    case PathEventType::kBranchPoint: return "branch_point";
    case PathEventType::kSnap: return "snap";
    case PathEventType::kLimit: return "limit";
  }
  return "unknown";
}

namespace {

using Clock = std::chrono::steady_clock;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Reciprocal condition (of the equilibrated matrix) below which the solve is
// minimum-norm, as the Newton backends.
constexpr double kSingularRcond = 1e-12;
// The tip wrenches (the closure's multipliers) weigh less in the metric than
// the geometry: they follow it, and the internal (self-stress) part of them
// can vary by many EI/L^2 on input paths while the shape barely changes.
constexpr double kWrenchScale = 100.0;

// A point of the curve with its tangent and the factored bordered Jacobian
// [G_y(y); row^T] (G_y = [J_x, r_t]), reused by the chord corrector of the
// next step and by event location.
struct Node {
  VectorXd y;      // (x, t)
  VectorXd tau;    // unit tangent in the metric
  VectorXd v;      // factor^-1 e_last (unnormalised tangent; row . v = 1)
  VectorXd row;    // the border row of the factor
  std::shared_ptr<BorderedFactor> factor;
  double s = 0.0;  // arclength on its branch
  bool analysed = false;
  EquilibriumAnalysis analysis;

  double t() const { return y(y.size() - 1); }
  double dt_ds() const { return tau(tau.size() - 1); }
  int det_sign() const { return factor->det_sign(); }
  bool singular() const { return factor->singular(); }
  bool stable() const { return analysis.stable; }
};

struct Correction {
  bool ok = false;
  VectorXd y;
  int iterations = 0;
  bool hard = false;  // needed full Newton or many iterations
  double residual = 0.0;
  std::string why;
};

enum class TestKind { kDtDs, kMargin, kDetSign };

class Tracer {
 public:
  Tracer(std::shared_ptr<const Manipulator> manipulator, const Inputs& u0, const Inputs& u1, const Wrench& F0,
         const Wrench& F1, const PathOptions& options)
      : problem_(manipulator, u0, F0), u0_(u0), du_(u1 - u0), F0_(F0), dF_(F1 - F0), opt_(options) {
    n_ = problem_.layout().size();
    data_ = problem_.make_data();
    // Natural scales of the unknowns (path.hpp): joints sqrt(20 / n) rad,
    // forces EI/L^2, moments EI/L, platform position L, angle 1 rad.
    const ForwardLayout& L = problem_.layout();
    const StripProperties& strip = manipulator->model.strips[0];
    const double len = strip.length, EI = strip.bending_stiffness();
    constexpr double kReferenceSegments = 20;  // the default model's
    scale_ = VectorXd::Ones(n_);
    scale_.head(3 * L.np).setConstant(std::sqrt(kReferenceSegments / manipulator->model.discretization.segments));
    for (int j = 0; j < kNumLimbs; ++j) {
      scale_(L.wrench(j)) = scale_(L.wrench(j) + 1) = kWrenchScale * EI / (len * len);
      scale_(L.wrench(j) + 2) = kWrenchScale * EI / len;
    }
    scale_(L.pose()) = scale_(L.pose() + 1) = len;
    set_metric(1.0);
  }

  int n() const { return n_; }
  const PathOptions& options() const { return opt_; }
  Inputs inputs_at(double t) const { return u0_ + t * du_; }
  Wrench load_at(double t) const { return F0_ + t * dF_; }
  const ForwardEquilibrium& problem_at(double t) {
    problem_.set_inputs(inputs_at(t));
    problem_.set_load(load_at(t));
    return problem_;
  }
  int corrector_iterations() const { return iterations_; }

  // The metric weights: D = c diag(1/scale) on x, and the 1/sqrt(2).
  void set_metric(double c) {
    w2_.resize(n_ + 1);
    w2_.head(n_) = (c / std::sqrt(2.0) * scale_.cwiseInverse()).cwiseAbs2();
    w2_(n_) = 0.5;
  }
  // c such that |D dx/dt| = 1 for the tangent direction v (with v_t = 1).
  double metric_constant(const VectorXd& v) const {
    const double m = v.head(n_).cwiseQuotient(scale_).norm();
    if (!(m > 1e-12) || !std::isfinite(m)) return 1.0;
    return std::clamp(1.0 / m, 1e-8, 1e8);
  }
  // The largest change between two states in the natural scales of the
  // geometry (joints in rad, platform position in strip lengths, angle in
  // rad); the wrenches follow the geometry and are left out.
  double geometry_distance(const VectorXd& a, const VectorXd& b) const {
    const ForwardLayout& L = problem_.layout();
    const VectorXd d = a.head(n_) - b.head(n_);
    // A joint spans 1/segments of its strip: its change times the segments
    // is a change of curvature times strip length, the same at every n.
    double out = d.head(3 * L.np).lpNorm<Eigen::Infinity>() * problem_.model().discretization.segments;
    for (int k = 0; k < 3; ++k) out = std::max(out, std::abs(d(L.pose() + k)) / scale_(L.pose() + k));
    return out;
  }
  double inner(const VectorXd& a, const VectorXd& b) const { return a.cwiseProduct(w2_).dot(b); }
  double norm(const VectorXd& a) const { return std::sqrt(inner(a, a)); }
  VectorXd metric_row(const VectorXd& tau) const { return w2_.cwiseProduct(tau); }
  VectorXd t_row() const {
    VectorXd e = VectorXd::Zero(n_ + 1);
    e(n_) = 1.0;
    return e;
  }

  bool residual(const VectorXd& y, VectorXd* G) {
    const double t = y(n_);
    problem_.set_load(load_at(t));
    x_ = y.head(n_);
    return problem_.evaluate_at(inputs_at(t), x_, G, nullptr, nullptr, data_) && G->allFinite();
  }
  // [G_y; row^T] at y, factored (bordered_factor.hpp), and G.
  bool factor(const VectorXd& y, const VectorXd& row, BorderedFactor* factor, VectorXd* G) {
    const double t = y(n_);
    problem_.set_load(load_at(t));
    x_ = y.head(n_);
    if (!problem_.evaluate_at(inputs_at(t), x_, G, nullptr, nullptr, data_) || !G->allFinite()) return false;
    g_t_ = problem_.input_derivative(x_, du_, data_);
    g_t_.noalias() += problem_.load_jacobian(x_) * dF_;
    if (!g_t_.allFinite()) return false;
    return factor->compute(problem_, data_, x_, g_t_, row, kSingularRcond);
  }

  // The bending signature and the potential energy at y (docs/model.md §11), as
  // describe_equilibrium computes them, from the workspace.
  bool shape_summary(const VectorXd& y, std::array<int, kNumLimbs>* bending, double* energy) {
    VectorXd G;
    if (!residual(y, &G)) return false;
    const ForwardLayout& L = problem_.layout();
    const double t = y(n_);
    *energy = -load_at(t).dot(y.segment<3>(L.pose()));
    for (int j = 0; j < kNumLimbs; ++j) {
      const LimbChain& chain = problem_.chain(j);
      (*bending)[j] = bending_direction(strip_points(chain, data_.kin[j]));
      const auto theta = y.segment(L.theta(j), L.np);
      *energy += 0.5 * theta.dot(chain.passive_stiffness.cwiseProduct(theta));
    }
    return true;
  }

  // A node at y: factor [G_y; row^T], tangent v = factor^-1 e_last, the
  // stability analysis if asked.
  bool make_node(const VectorXd& y, const VectorXd& row, bool analyse, Node* node) {
    VectorXd G;
    node->factor = std::make_shared<BorderedFactor>();
    if (!factor(y, row, node->factor.get(), &G)) return false;
    VectorXd e = VectorXd::Zero(n_ + 1);
    e(n_) = 1.0;
    node->v = node->factor->solve(e);
    if (!node->v.allFinite()) return false;
    const double nv = norm(node->v);
    if (!(nv > 0)) return false;
    node->tau = node->v / nv;
    node->row = row;
    node->y = y;
    node->analysed = false;
    if (analyse) this->analyse(node);
    return true;
  }
  void analyse(Node* node) {
    if (node->analysed) return;
    node->analysis = analyze_forward_state(problem_at(node->t()), node->y.head(n_));
    node->analysed = true;
  }

  // Solves G(y) = 0 with c . y = gamma from y_pred: chord iterations on the
  // base node's factor with its border row replaced by c (Sherman-Morrison),
  // full Newton when they stall.
  Correction correct(const Node& base, const VectorXd& y_pred, const VectorXd& c, double gamma) {
    Correction out;
    out.y = y_pred;
    VectorXd G, rhs(n_ + 1), delta;
    const double denom = c.dot(base.v);
    bool newton = !(std::abs(denom) > 1e-14 * c.norm() * base.v.norm());
    double previous = std::numeric_limits<double>::infinity(), first = 0.0;
    BorderedFactor newton_factor;
    for (int it = 0;; ++it) {
      if (!residual(out.y, &G)) {
        out.why = "the residual cannot be evaluated at the corrector's iterate";
        return out;
      }
      const double res = G.lpNorm<Eigen::Infinity>();
      out.residual = res;
      if (it == 0) first = std::max(res, opt_.corrector_tolerance);
      if (res <= opt_.corrector_tolerance) {
        out.ok = true;
        out.iterations = it;
        iterations_ += it;
        if (it > 8) out.hard = true;
        return out;
      }
      if (it >= opt_.max_corrector_iterations) {
        std::ostringstream os;
        os << "the corrector did not converge in " << it << " iterations (|r|_inf = " << res << ")";
        out.why = os.str();
        iterations_ += it;
        return out;
      }
      if (res > 1e4 * first) {
        out.why = "the corrector diverged";
        iterations_ += it;
        return out;
      }
      if (!newton && it >= 1 && res > 0.25 * previous) newton = out.hard = true;  // the chord stalls
      previous = res;
      rhs.head(n_) = -G;
      rhs(n_) = gamma - c.dot(out.y);
      if (!newton) {
        const VectorXd z = base.factor->solve(rhs);
        delta = z - base.v * ((c - base.row).dot(z) / denom);
      } else {
        if (!factor(out.y, c, &newton_factor, &G)) {
          out.why = "the Jacobian cannot be evaluated at the corrector's iterate";
          return out;
        }
        delta = newton_factor.solve(rhs);
      }
      if (!delta.allFinite()) {
        out.why = "the corrector's linear solve failed";
        return out;
      }
      out.y += delta;
    }
  }

  // The point at arclength s from base along its tangent (a node, with the
  // border row of base's tangent), for event location.
  bool node_at(const Node& base, double s, bool analyse, Node* node) {
    const VectorXd c = metric_row(base.tau);
    Correction cor = correct(base, base.y + s * base.tau, c, c.dot(base.y) + s);
    if (!cor.ok) return false;
    if (!make_node(cor.y, c, analyse, node)) return false;
    node->s = base.s + s;
    return true;
  }

  double test_value(const Node& n, TestKind kind) const {
    switch (kind) {
      case TestKind::kDtDs: return n.dt_ds();
      case TestKind::kMargin: {
        // Continuous, with the sign of `stable`.
        const double m = n.analysis.stability_margin;
        return n.analysis.stable ? std::max(m, 1e-300) : std::min(m, -1e-300);
      }
      case TestKind::kDetSign: return n.det_sign();
    }
    return 0.0;
  }

  // Locates the zero of a test function between base (s = 0) and end (s =
  // s_end), whose values have opposite signs: Illinois' secant (bisection
  // for the determinant's sign) until the bracket is <= event_tolerance.
  // Returns the bracket end of smaller |f| (the one on base's side for the
  // sign). Returns false if a corrector failed inside the bracket (then
  // *out is the best bracket end so far).
  bool locate(const Node& base, const Node& end, double s_end, TestKind kind, Node* out, int* evaluations) {
    const bool analyse = kind == TestKind::kMargin;
    Node a = base, b = end;
    double sa = 0.0, sb = s_end, fa = test_value(a, kind), fb = test_value(b, kind);
    const double tol = opt_.event_tolerance;
    int side = 0;
    bool ok = true;
    *evaluations = 0;
    while (sb - sa > tol && *evaluations < 100) {
      double sc;
      if (kind == TestKind::kDetSign) {
        sc = 0.5 * (sa + sb);
      } else {
        sc = (sa * fb - sb * fa) / (fb - fa);
        if (!(sc > sa && sc < sb)) sc = 0.5 * (sa + sb);
        // Keep every iterate at least tol/2 inside: the bracket then closes
        // to tol even where the secant converges from one side.
        sc = std::clamp(sc, sa + 0.5 * tol, sb - 0.5 * tol);
      }
      Node c;
      ++*evaluations;
      if (!node_at(base, sc, analyse, &c)) {
        ok = false;
        break;
      }
      const double fc = test_value(c, kind);
      if (fc == 0.0) {
        a = c;
        sa = sb = sc;
        fa = 0.0;
        break;
      }
      if ((fc > 0) == (fb > 0)) {
        b = c;
        sb = sc;
        fb = fc;
        if (side == -1) fa *= 0.5;
        side = -1;
      } else {
        a = c;
        sa = sc;
        fa = fc;
        if (side == +1) fb *= 0.5;
        side = +1;
      }
    }
    if (kind == TestKind::kDetSign) {
      *out = a;
    } else {
      const double ta = std::abs(test_value(a, kind)), tb = std::abs(test_value(b, kind));
      *out = ta <= tb ? a : b;
    }
    return ok;
  }

  // Full Newton with t fixed, from *y (used to polish the start).
  bool newton_fixed_t(VectorXd* y, int max_iterations) {
    VectorXd G, rhs(n_ + 1);
    BorderedFactor f;
    for (int it = 0; it <= max_iterations; ++it) {
      if (!factor(*y, t_row(), &f, &G)) return false;
      if (G.lpNorm<Eigen::Infinity>() <= opt_.corrector_tolerance) return true;
      if (it == max_iterations) return false;
      rhs.head(n_) = -G;
      rhs(n_) = 0.0;
      const VectorXd d = f.solve(rhs);
      if (!d.allFinite()) return false;
      *y += d;
      ++iterations_;
    }
    return false;
  }

 private:
  ForwardEquilibrium problem_;
  Inputs u0_, du_;
  Wrench F0_, dF_;
  PathOptions opt_;
  int n_ = 0;
  ForwardData data_;
  VectorXd x_, g_t_, scale_, w2_;
  int iterations_ = 0;
};

// A small first-buckling-mode bow of each strip (signs +-1, 0: none), as
// solve_forward uses to leave the straight state on a chosen side.
void add_bow(const ForwardEquilibrium& problem, const int (&signs)[3], VectorXd* x) {
  const Discretization& d = problem.model().discretization;
  const double eps = 0.02 / d.segments;
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < d.segments; ++i)
      (*x)(problem.layout().theta(j) + passive_revolute_index(d, i)) +=
          signs[j] * eps * std::cos(2 * M_PI * (i + 0.5) / d.segments);
}

struct Snap {
  bool found = false;
  Node target;
  std::string message;
};

// The stable equilibrium the platform snaps to from the fold node, at the
// fold's t (path.hpp).
Snap find_snap(Tracer& tr, const Node& fold, const PathOptions& opt, const Deadline& deadline) {
  Snap out;
  const int n = tr.n();
  const double t = fold.t();
  const VectorXd x_fold = fold.y.head(n);
  // The pushes go along the fold's tangent. At the located fold dt/ds = 0
  // (to the bracket), so its state part is J_x's null vector: its joints
  // and pose are the critical mode, and it points where the path was
  // heading. The stable branch it came along meets the unstable one there,
  // and at the fold's t the energy falls beyond the unstable side (the
  // cubic's downhill): that side first. No eigensolver is needed, and the
  // structured eigenpair is off where the axial stiffness of the strips
  // dwarfs their bending (with axial compliance at n = 20: 0.64 for an
  // eigenvalue of -2e-8, and a mode at |cos| = 0.75 from the null vector).
  const ForwardEquilibrium& p0 = tr.problem_at(t);
  const int m = 3 * p0.layout().np;
  VectorXd mode = energy_variables(p0, fold.tau.head(n));
  const double joint_inf = mode.head(m).lpNorm<Eigen::Infinity>();
  if (!(joint_inf > 0) || !mode.allFinite()) {
    out.message = "the fold's tangent moves no joint: no direction to push the fold state along";
    return out;
  }
  // The pushes are amounts of bending, not of one joint's angle: a joint
  // spans 1/segments of its strip, so the mode is scaled to a largest
  // joint change of 1/segments rad (a largest curvature change of 1 rad
  // per strip length). Per joint, the pushes would bend a strip of 1000
  // segments 50 times as far as one of 20, far past the snap.
  const int segments = p0.model().discretization.segments;
  mode /= joint_inf * segments;
  const VectorXd xe = energy_variables(p0, x_fold);
  const Multipliers lambda = tip_multipliers(p0, x_fold);
  // (sign along the tangent, amount [rad of curvature change times strip
  // length]); at 20 segments a joint moves by 0.01, 0.05 and 0.2 rad.
  const std::vector<std::pair<double, double>> pushes{{+1, 0.2}, {+1, 1.0}, {-1, 0.2},
                                                      {-1, 1.0}, {+1, 4.0}, {-1, 4.0}};
  const double fold_energy = describe_equilibrium(tr.problem_at(t), x_fold).energy;
  // A snap starts at rest at the fold and loses energy on its way: a
  // target of higher potential energy cannot be reached (the descent can
  // end there from a push that climbed). Round-off of V: ~1e-12 of it.
  const double energy_ceiling = fold_energy - 1e-12 * std::max(1.0, std::abs(fold_energy));
  int climbed = 0;
  std::vector<std::string> solvers{opt.snap_solver};
  if (opt.snap_solver != "newton") solvers.push_back("newton");
  int tried = 0, converged = 0;
  for (const std::string& name : solvers) {
    ForwardBackendOptions options = forward_backend(name).defaults;
    options.deadline = deadline;
    std::unique_ptr<ForwardBackend> backend = make_forward_backend(name, options);
    for (const auto& [sign, amount] : pushes) {
      if (deadline.passed()) break;
      const ForwardEquilibrium& p = tr.problem_at(t);
      VectorXd x = forward_state(p, xe + sign * amount * mode, lambda);
      ++tried;
      SolveReport rep = backend->solve(p, &x);
      if (!rep.converged()) continue;
      ++converged;
      VectorXd y(n + 1);
      y.head(n) = x;
      y(n) = t;
      Node node;
      if (!tr.make_node(y, tr.t_row(), true, &node)) continue;
      if (!node.stable()) continue;
      if (tr.geometry_distance(y, fold.y) <= opt.snap_min_distance) continue;
      const double target_energy = describe_equilibrium(tr.problem_at(t), x).energy;
      if (!(target_energy < energy_ceiling)) {
        ++climbed;
        continue;
      }
      out.found = true;
      out.target = node;
      std::ostringstream os;
      os << "snapped at t = " << t << " from the fold (stability margin " << fold.analysis.stability_margin
         << ") to a stable equilibrium "
         << "(margin " << node.analysis.stability_margin << ") found by " << name << " from a push along the critical mode of " << amount
         << " rad of curvature change times strip length (largest joint change " << amount / segments
         << " rad); energy change "
         << target_energy - fold_energy << " J";
      out.message = os.str();
      return out;
    }
  }
  std::ostringstream os;
  os << "no stable equilibrium to snap to at the fold t = " << t << ": " << tried << " descents from the fold state "
     << "pushed along the critical mode, " << converged << " converged, none to a stable equilibrium distinct from "
     << "the fold and of lower energy";
  if (climbed > 0) os << " (" << climbed << " stable, distinct, but of higher energy than the fold: not reachable by a snap)";
  out.message = os.str();
  return out;
}

}  // namespace

PathResult follow_path(std::shared_ptr<const Manipulator> manipulator, const ForwardResult& start, const Inputs& u1,
                       const Wrench& F1, const PathOptions& opt) {
  const auto t0 = Clock::now();
  std::string why;
  if (!opt.validate(&why)) throw std::invalid_argument(why);
  if (!manipulator) throw std::invalid_argument("follow_path needs a manipulator");
  if (!start.has_equilibrium()) throw std::invalid_argument("the start of the path is not an equilibrium");
  if (!u1.allFinite()) throw std::invalid_argument("the path's end inputs are not finite");
  if (!F1.allFinite()) throw std::invalid_argument("the path's end load is not finite");
  forward_backend(opt.snap_solver);  // throws for an unknown name
  const int expected = 3 * manipulator->passive_joints_per_limb + 12;
  if (start.state.size() != expected) {
    std::ostringstream os;
    os << "the start state has " << start.state.size() << " unknowns, this model's forward problem " << expected;
    throw std::invalid_argument(os.str());
  }

  const double h0 = opt.initial_step > 0 ? opt.initial_step : 1.0 / opt.steps;
  const double hmax = opt.max_step > 0 ? opt.max_step : 1.0 / opt.steps;
  const double cos_turn = std::cos(opt.max_turn);

  Tracer tr(manipulator, start.inputs, u1, start.load, F1, opt);
  const int n = tr.n();
  PathResult result;
  result.report.solver = "path";
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  const Deadline deadline = Deadline::in(opt.time_limit_s);  // for the snap solves

  int branch = 0;
  auto make_point = [&](const Node& node) {
    PathPoint p;
    p.t = node.t();
    p.s = node.s;
    p.branch = branch;
    p.inputs = tr.inputs_at(p.t);
    p.load = tr.load_at(p.t);
    p.state = node.y.head(n);
    p.pose = p.state.segment<3>(n - 3);
    p.stable = node.analysis.stable;
    p.stability_margin = node.analysis.stability_margin;
    tr.shape_summary(node.y, &p.bending, &p.energy);
    p.limb_order = limb_order(p.inputs);
    p.dt_ds = node.dt_ds();
    return p;
  };
  auto add_event = [&](PathEventType type, const Node& node, std::string message) {
    PathEvent e;
    e.type = type;
    e.t = node.t();
    e.s = node.s;
    e.inputs = tr.inputs_at(e.t);
    e.load = tr.load_at(e.t);
    e.state = node.y.head(n);
    e.pose = e.state.segment<3>(n - 3);
    e.stability_margin = node.analysis.stability_margin;
    e.message = std::move(message);
    result.events.push_back(e);
    return static_cast<int>(result.events.size()) - 1;
  };
  auto finish = [&](SolveStatus status, const std::string& message, const Node* last) {
    result.report.status = status;
    result.report.message = message;
    result.report.iterations = tr.corrector_iterations();
    if (last) {
      result.report.residual_inf = 0.0;
      VectorXd G;
      if (tr.residual(last->y, &G)) result.report.residual_inf = G.lpNorm<Eigen::Infinity>();
    }
    if (status == SolveStatus::kConverged && last) {
      SolveReport rep;
      rep.status = SolveStatus::kConverged;
      rep.solver = "path";
      rep.iterations = result.report.iterations;
      rep.residual_inf = result.report.residual_inf;
      rep.message = message;
      result.end = equilibrium_result(tr.problem_at(1.0), last->y.head(n), rep, true);
      result.end.report.time_s = elapsed();
    } else {
      result.end = ForwardResult{};
      result.end.inputs = u1;
      result.end.load = F1;
      result.end.report = result.report;
    }
    result.report.time_s = elapsed();
    result.end.report.time_s = result.report.time_s;
    return result;
  };
  auto limit = [&](SolveStatus status, const std::string& message, const Node& last) {
    std::ostringstream os;
    os << message << " (path followed to t = " << last.t() << ")";
    add_event(PathEventType::kLimit, last, os.str());
    return finish(status, os.str(), &last);
  };

  // The start, polished to the corrector tolerance if needed.
  VectorXd y(n + 1);
  y.head(n) = start.state;
  y(n) = 0.0;
  {
    VectorXd G;
    if (!tr.residual(y, &G) || G.lpNorm<Eigen::Infinity>() > opt.corrector_tolerance) {
      if (!tr.newton_fixed_t(&y, 20)) {
        result.report.status = SolveStatus::kNoProgress;
        result.report.message = "the start is not an equilibrium at the start inputs and load (Newton from it failed)";
        return finish(SolveStatus::kNoProgress, result.report.message, nullptr);
      }
    }
  }
  Node cur;
  if (!tr.make_node(y, tr.t_row(), false, &cur)) {
    return finish(SolveStatus::kNumericalFailure, "the tangent at the start cannot be computed", nullptr);
  }
  tr.set_metric(tr.metric_constant(cur.v));
  cur.tau = cur.v / tr.norm(cur.v);
  tr.analyse(&cur);
  result.points.push_back(make_point(cur));
  std::ostringstream notes;  // branch points, snaps and a singular start, for the final message
  if (cur.singular() || !cur.analysis.wrenches_unique) {
    // A singular start (docs/model.md §14: parallel straight strips, where the
    // tip wrenches are not determined, or a bifurcation such as outer drives
    // moved symmetrically from home): its tangent is not the branch's. The
    // first step is a natural-parameter one, to t1 = h0: damped Newton
    // (minimum-norm steps) from the start, as is and with small bows of the
    // strips to choose a side; else solve_forward at t1 from the start's
    // pose (beam-theory shapes), else by its continuation from the straight
    // configuration. The first result that is stable (any if the start is
    // not) and near the start (platform within 0.1 L) is kept, and the
    // continuation starts afresh from it.
    const double t1 = std::min(h0, 1.0);
    const ForwardEquilibrium& p1 = tr.problem_at(t1);
    const Inputs u_t1 = p1.inputs();
    const Wrench F_t1 = p1.load();
    const Pose start_pose = cur.y.segment<3>(n - 3);
    const double len = manipulator->model.strips[0].length;
    std::vector<std::pair<VectorXd, std::string>> candidates;
    {
      std::unique_ptr<ForwardBackend> newton = make_forward_backend("newton");
      const int bows[4][3] = {{0, 0, 0}, {1, 1, 1}, {-1, -1, -1}, {1, -1, 1}};
      for (const auto& bow : bows) {
        VectorXd x = cur.y.head(n);
        add_bow(tr.problem_at(t1), bow, &x);
        if (newton->solve(tr.problem_at(t1), &x).converged())
          candidates.emplace_back(x, bow[0] == 0 ? "damped Newton" : "damped Newton from bowed strips");
      }
    }
    auto accept_first = [&]() {
      for (const auto& [x, how] : candidates) {
        VectorXd y1(n + 1);
        y1.head(n) = x;
        y1(n) = t1;
        Node first;
        if (!tr.make_node(y1, tr.t_row(), true, &first)) continue;
        if (!first.stable() && cur.stable()) continue;
        if ((x.segment<3>(n - 3) - start_pose).head<2>().norm() > 0.1 * len) continue;
        if (!first.singular()) {
          tr.set_metric(tr.metric_constant(first.v));
          first.tau = first.v / tr.norm(first.v);
        }
        first.s = t1;
        cur = first;
        result.points.push_back(make_point(cur));
        notes << "the start is singular (undetermined tip wrenches or a bifurcation, docs/model.md §14): first step to t = "
              << t1 << " by " << how;
        return true;
      }
      return false;
    };
    bool done = accept_first();
    for (int attempt = 0; attempt < 2 && !done; ++attempt) {
      candidates.clear();
      ForwardSolveOptions fo;
      if (attempt == 0) fo.guess_pose = start_pose;
      const ForwardResult r = solve_forward(manipulator, u_t1, F_t1, fo);
      if (r.has_equilibrium())
        candidates.emplace_back(r.state, attempt == 0 ? "solve_forward from the start's pose"
                                                      : "solve_forward's continuation from the straight configuration");
      done = accept_first();
    }
  }

  double h = h0;
  bool force_end = false;
  int singular_steps = 0;
  while (true) {
    if (cur.t() >= 1.0) {
      std::ostringstream os;
      os << "reached t = 1 in " << result.points.size() << " points, " << result.events.size() << " events";
      const std::string n_notes = notes.str();
      if (!n_notes.empty()) os << " (" << n_notes << ")";
      if (singular_steps > 0)
        os << "; " << singular_steps << " steps from singular points (undetermined tip wrenches or a bifurcation, "
           << "docs/model.md §14): minimum-norm tangents, the branch followed from there is not the only one";
      return finish(SolveStatus::kConverged, os.str(), &cur);
    }
    if (!(cur.dt_ds() > 0))
      return limit(SolveStatus::kNoProgress, "the tangent does not point towards increasing t here (dt/ds <= 0)", cur);
    // One pass adds at most two points (an event's state and the next point).
    if (static_cast<int>(result.points.size()) + 2 > opt.max_points)
      return limit(SolveStatus::kIterationLimit, "the point budget (max_points) ran out", cur);
    if (opt.time_limit_s > 0 && elapsed() > opt.time_limit_s) {
      result.time_limit_reached = true;
      std::ostringstream os;
      os << "the time limit of " << opt.time_limit_s << " s was reached";
      return limit(SolveStatus::kIterationLimit, os.str(), cur);
    }
    // Predictor: along the tangent, or onto t = 1 when it would pass it.
    const double tau_t = cur.dt_ds();
    // (force_end: the last step passed t = 1; an end step too long for its
    // corrector is refused and halves h like any other.)
    const bool end_step = tau_t > 0 && (force_end || cur.t() + h * tau_t >= 1.0);
    VectorXd c, y_pred;
    double gamma, step;
    if (end_step) {
      step = (1.0 - cur.t()) / tau_t;
      y_pred = cur.y + step * cur.tau;
      y_pred(n) = 1.0;
      c = tr.t_row();
      gamma = 1.0;
    } else {
      step = h;
      y_pred = cur.y + h * cur.tau;
      c = tr.metric_row(cur.tau);
      gamma = c.dot(cur.y) + h;
    }
    Correction cor = tr.correct(cur, y_pred, c, gamma);
    Node next;
    std::string refused;
    // From a singular point (parallel straight strips, a bifurcation:
    // docs/model.md §14) the tangent is a minimum-norm one, not the branch's: the
    // checks that compare the step with it do not apply there.
    const bool singular = cur.singular();
    if (singular) ++singular_steps;
    if (!cor.ok) {
      refused = cor.why;
    } else if (!singular && tr.norm(cor.y - y_pred) > std::max(step, 0.0)) {
      refused = "the corrector moved the point farther than the step";
    } else if (!tr.make_node(cor.y, tr.metric_row(cur.tau), true, &next)) {
      refused = "the tangent cannot be computed";
    } else if (!singular && tr.inner(cur.tau, next.tau) < cos_turn) {
      refused = "the tangent turned by more than max_turn";
    } else if (!end_step && next.t() > 1.0) {
      force_end = true;  // passed t = 1: land on it from cur instead
      continue;
    }
    const double s_next = refused.empty() ? tr.inner(cur.tau, next.y - cur.y) : 0.0;
    if (refused.empty()) {
      next.s = cur.s + s_next;
      const bool fold = next.dt_ds() <= 0.0;  // cur.dt_ds() > 0 (checked above)
      const bool stability = cur.stable() != next.stable();
      const bool det = cur.det_sign() * next.det_sign() < 0;
      if (end_step && (fold || stability || det)) {
        // An event before t = 1: find it with ordinary steps.
        force_end = false;
        h = std::max(0.5 * s_next, opt.min_step);
        if (0.5 * s_next < opt.min_step) return limit(SolveStatus::kNoProgress, "the continuation stalled near t = 1", cur);
        continue;
      }
      if (fold) {
        Node fold_node;
        int evaluations = 0;
        tr.locate(cur, next, s_next, TestKind::kDtDs, &fold_node, &evaluations);
        tr.analyse(&fold_node);
        PathPoint fp = make_point(fold_node);
        std::ostringstream fm;
        fm << "fold (maximum of t) at t = " << fold_node.t() << ", located to " << opt.event_tolerance
           << " in arclength in " << evaluations << " corrections; dt/ds = " << fold_node.dt_ds();
        fp.event = add_event(PathEventType::kFold, fold_node, fm.str());
        result.points.push_back(fp);
        if (!opt.snap) {
          return limit(SolveStatus::kNoProgress, "a fold ends the branch and snapping is off", fold_node);
        }
        Snap snap = find_snap(tr, fold_node, opt, deadline);
        if (!snap.found && deadline.passed()) {
          result.time_limit_reached = true;
          std::ostringstream os;
          os << "the time limit of " << opt.time_limit_s << " s was reached while looking for the snap from the fold";
          return limit(SolveStatus::kIterationLimit, os.str(), fold_node);
        }
        if (!snap.found) return limit(SolveStatus::kNoProgress, snap.message, fold_node);
        ++branch;
        Node target = snap.target;
        target.s = 0.0;
        const int e = add_event(PathEventType::kSnap, target, snap.message);
        result.events[e].from_pose = fold_node.y.segment<3>(n - 3);
        PathPoint tp = make_point(target);
        result.events[e].energy_change = tp.energy - fp.energy;
        tp.event = e;
        result.points.push_back(tp);
        notes << (notes.str().empty() ? "" : "; ") << "snap at t = " << target.t();
        cur = target;
        h = h0;
        force_end = false;
        continue;
      }
      if ((stability || det) && opt.detect_branch_points) {
        Node bp;
        int evaluations = 0;
        const TestKind kind = stability ? TestKind::kMargin : TestKind::kDetSign;
        tr.locate(cur, next, s_next, kind, &bp, &evaluations);
        tr.analyse(&bp);
        {
          PathPoint bpp = make_point(bp);
          std::ostringstream bm;
          bm << "branch point at t = " << bp.t() << " (" << (stability ? "stability changes" : "det changes sign")
             << " without a fold; " << (next.stable() ? "stable" : "unstable") << " after it), located to "
             << opt.event_tolerance << " in arclength in " << evaluations << " corrections";
          bpp.event = add_event(PathEventType::kBranchPoint, bp, bm.str());
          result.points.push_back(bpp);
          notes << (notes.str().empty() ? "" : "; ") << "branch point at t = " << bp.t();
        }
      }
      // Accept.
      cur = next;
      if (end_step) cur.y(n) = 1.0;  // the constraint held it there to round-off
      result.points.push_back(make_point(cur));
      if (!cor.hard && cor.iterations <= 3) h = std::min(hmax, 1.5 * h);
      else if (cor.hard || cor.iterations > 6) h = std::max(opt.min_step, 0.7 * h);
      h = std::min(h, hmax);
      force_end = false;
      continue;
    }
    // Refused: halve.
    ++result.steps_refused;
    force_end = false;
    h = 0.5 * std::min(h, step);
    if (h < opt.min_step) {
      std::ostringstream os;
      os << "the continuation stalled: step below min_step = " << opt.min_step << " (" << refused << ")";
      return limit(SolveStatus::kNoProgress, os.str(), cur);
    }
  }
}

}  // namespace ppcm
