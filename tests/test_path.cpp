// The path tests: pseudo-arclength continuation (follow_path) against
// independent fine sweeps with plain Newton, the forward solve and the
// equilibrium analysis; the load derivative it adds against central
// differences; its O(n) bordered factor against the dense bordered
// Jacobian; its options.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

#include "bordered_factor.hpp"  // solvers/drive/src
#include "energy_points.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/reduced_energy_hessian.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/path.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {
namespace {

using Eigen::VectorXd;

Inputs make_inputs(double q1, double p1, double q2, double p2, double q3, double p3) {
  Inputs u;
  u << q1, p1, q2, p2, q3, p3;
  return u;
}

// The fold case: near-upright inputs (home with every revolute input tilted
// by 0.02 rad towards -x, an imperfection that makes the platform sway to
// -x) under a compressive dead load ramp fy: 0 -> -14 N. The three strips'
// sway (fixed-guided Euler) load is 3 pi^2 EI / L^2 = 10.2 N; with the
// imperfection the branch reaches a maximum load a little below it (a fold)
// and the platform snaps.
const Inputs kFoldInputs = make_inputs(-0.04, 0.02, 0.0, 0.02, 0.04, 0.02);
const Wrench kFoldEndLoad(0.0, -14.0, 0.0);

std::shared_ptr<const Manipulator> default_manipulator() {
  static const std::shared_ptr<const Manipulator> m = make_manipulator(default_model());
  return m;
}

ForwardResult start_at(const std::shared_ptr<const Manipulator>& m, const Inputs& u, const Wrench& load) {
  ForwardResult r = solve_forward(m, u, load, ForwardSolveOptions{});
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  return r;
}

double residual_inf(const std::shared_ptr<const Manipulator>& m, const Inputs& u, const Wrench& load,
                    const VectorXd& x) {
  ForwardEquilibrium p(m, u, load);
  ForwardData d = p.make_data();
  VectorXd r;
  if (!p.evaluate(x, &r, nullptr, d)) return std::numeric_limits<double>::infinity();
  return r.lpNorm<Eigen::Infinity>();
}

// The independent sweep: fy in steps of `step` N, plain Newton ("newton")
// from the previous solution, until the solve fails, the pose jumps (another
// branch) or the equilibrium is no longer stable. Returns the last stable
// load fy (the fold lies between it and fy - step).
double sweep_last_stable_fy(const std::shared_ptr<const Manipulator>& m, const ForwardResult& start, double step) {
  ForwardEquilibrium p(m, start.inputs, start.load);
  std::unique_ptr<ForwardBackend> newton = make_forward_backend("newton");
  VectorXd x = start.state;
  const int pose = p.layout().pose();
  double last = start.load(1);
  for (int k = 1; k < 100000; ++k) {
    const double fy = start.load(1) - k * step;
    p.set_load(Wrench(0.0, fy, 0.0));
    VectorXd xt = x;
    if (!newton->solve(p, &xt).converged()) break;
    if ((xt.segment<3>(pose) - x.segment<3>(pose)).norm() > 0.01) break;
    if (!analyze_forward_state(p, xt).stable) break;
    x = xt;
    last = fy;
  }
  return last;
}

TEST(PathLoadJacobian, MatchesCentralDifferences) {
  // At a bent, loaded, non-equilibrium state (so that every row is live).
  auto m = default_manipulator();
  const Inputs u = make_inputs(-0.06, 0.3, 0.0, 0.1, 0.05, -0.2);
  const Wrench F(1.0, -2.0, 0.05);
  ForwardResult eq = start_at(m, u, F);
  ASSERT_TRUE(eq.has_equilibrium());
  VectorXd x = eq.state;
  x(3) += 0.01;
  x(x.size() - 3) += 0.003;  // the platform x: the moment row depends on it
  ForwardEquilibrium p(m, u, F);
  ForwardData d = p.make_data();
  const Eigen::MatrixXd J = p.load_jacobian(x);
  ASSERT_EQ(J.rows(), p.layout().size());
  ASSERT_EQ(J.cols(), 3);
  const double h = 1e-3;  // the residual is affine in the load: differences are exact up to round-off
  for (int k = 0; k < 3; ++k) {
    VectorXd rp, rm;
    Wrench Fp = F, Fm = F;
    Fp(k) += h;
    Fm(k) -= h;
    p.set_load(Fp);
    ASSERT_TRUE(p.evaluate(x, &rp, nullptr, d));
    p.set_load(Fm);
    ASSERT_TRUE(p.evaluate(x, &rm, nullptr, d));
    const VectorXd fd = (rp - rm) / (2 * h);
    // Round-off of residual entries of O(1) over 2h: ~1e-16 / 1e-3.
    EXPECT_LT((fd - J.col(k)).lpNorm<Eigen::Infinity>(), 1e-10) << "load component " << k;
  }
  // Only the platform rows depend on the load.
  Eigen::MatrixXd others = J;
  others.middleRows(p.layout().platform_row(), 3).setZero();
  EXPECT_EQ(others.lpNorm<Eigen::Infinity>(), 0.0);
  // With a held pose no row does.
  p.set_held_pose(Pose(0.0, 0.24, 0.0));
  VectorXd rp, rm;
  p.set_load(F + Wrench(h, h, h));
  ASSERT_TRUE(p.evaluate(x, &rp, nullptr, d));
  p.set_load(F - Wrench(h, h, h));
  ASSERT_TRUE(p.evaluate(x, &rm, nullptr, d));
  EXPECT_EQ((rp - rm).lpNorm<Eigen::Infinity>(), 0.0);
  EXPECT_EQ(p.load_jacobian(x).lpNorm<Eigen::Infinity>(), 0.0);
}

// A bent, loaded state off equilibrium (every row live), on a model with
// or without axial compliance, n = 12.
struct OffEquilibrium {
  std::shared_ptr<const Manipulator> m;
  Inputs u = make_inputs(-0.06, 0.3, 0.0, 0.1, 0.05, -0.2);
  Wrench F = Wrench(1.0, -2.0, 0.05);
  VectorXd x;
  explicit OffEquilibrium(bool axial) {
    Model model = default_model();
    model.discretization.segments = 12;
    model.discretization.axial_compliance = axial;
    m = make_manipulator(model);
    ForwardResult eq = start_at(m, u, F);
    x = eq.state;
    for (int i = 0; i < x.size(); ++i) x(i) += 1e-3 * (0.1 + std::abs(x(i))) * std::sin(1.7 * i + 0.3);
  }
};

TEST(PathInputDerivative, IsTheDenseInputJacobianAlongTheDirection) {
  const Inputs du = make_inputs(0.3, -1.0, 0.2, 0.5, -0.4, 0.7);
  for (const bool axial : {false, true}) {
    const OffEquilibrium s(axial);
    ForwardEquilibrium p(s.m, s.u, s.F);
    ForwardData d = p.make_data();
    Eigen::MatrixXd Ju;
    VectorXd r;
    ASSERT_TRUE(p.evaluate_at(s.u, s.x, &r, nullptr, &Ju, d));
    const VectorXd dense = Ju * du;
    const VectorXd g = p.input_derivative(s.x, du, d);
    // The same products summed in another order: round-off of |Ju| |du|
    // (1.5e-17 of it here; 1e-14 leaves room for other compilers).
    const double scale = (Ju.cwiseAbs() * du.cwiseAbs()).lpNorm<Eigen::Infinity>();
    EXPECT_LT((g - dense).lpNorm<Eigen::Infinity>(), 1e-14 * scale) << "axial " << axial;
    EXPECT_GT(dense.lpNorm<Eigen::Infinity>(), 1e-3 * scale);  // not a vanishing comparison
  }
}

// det M's sign as the dense LU has it: det(P) prod sign(U_ii).
int dense_det_sign(const Eigen::MatrixXd& M) {
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(M);
  int sign = lu.permutationP().determinant() > 0 ? 1 : -1;
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    if (lu.matrixLU()(i, i) < 0) sign = -sign;
  return sign;
}

// The dense bordered Jacobian [J_x, g_t; row^T] the O(n) factor stands for.
Eigen::MatrixXd dense_bordered(const Eigen::MatrixXd& Jx, const VectorXd& g_t, const VectorXd& row) {
  const Eigen::Index N = Jx.rows();
  Eigen::MatrixXd M(N + 1, N + 1);
  M.topLeftCorner(N, N) = Jx;
  M.col(N).head(N) = g_t;
  M.row(N) = row.transpose();
  return M;
}

TEST(BorderedFactor, SolvesAndSignsAsTheDenseBorderedJacobian) {
  const Inputs du = make_inputs(0.3, -1.0, 0.2, 0.5, -0.4, 0.7);
  const Wrench dF(0.5, -3.0, 0.1);
  // Without and with a held pose (platform rows pose - held).
  for (const bool axial : {false, true})
    for (const bool held : {false, true}) {
    SCOPED_TRACE(std::string("axial ") + (axial ? "yes" : "no") + ", held pose " + (held ? "yes" : "no"));
    const OffEquilibrium s(axial);
    ForwardEquilibrium p(s.m, s.u, s.F);
    if (held) p.set_held_pose(Pose(s.x.tail<3>() + Eigen::Vector3d(0.001, -0.002, 0.01)));
    ForwardData d = p.make_data();
    const int N = p.layout().size();
    Eigen::MatrixXd Jx, Ju;
    VectorXd r;
    ASSERT_TRUE(p.evaluate_at(s.u, s.x, &r, &Jx, &Ju, d));
    const VectorXd g_t = Ju * du + p.load_jacobian(s.x) * dF;
    // Border rows: the arclength row of a tangent-like direction, its
    // negative (det M changes sign with it), and dt.
    VectorXd c(N + 1);
    for (int i = 0; i <= N; ++i) c(i) = std::cos(0.9 * i + 0.2) / (1.0 + 0.01 * i);
    VectorXd e_t = VectorXd::Zero(N + 1);
    e_t(N) = 1.0;
    for (const VectorXd& row : {VectorXd(c), VectorXd(-c), e_t}) {
      const Eigen::MatrixXd M = dense_bordered(Jx, g_t, row);
      BorderedFactor f;
      ASSERT_TRUE(f.compute(p, d, s.x, g_t, row, 1e-12));
      ASSERT_FALSE(f.singular());
      EXPECT_EQ(f.det_sign(), dense_det_sign(M));
      VectorXd b(N + 1);
      for (int i = 0; i <= N; ++i) b(i) = std::sin(1.3 * i + 0.5);
      const VectorXd y = f.solve(b);
      ASSERT_TRUE(y.allFinite());
      // Backward error, row by row (the closure rows ~1 and the axial joint
      // rows ~1e8 N/m span eight orders): a stable elimination leaves
      // round-off times a modest growth, 1e-14 here; 1e-12 allows 100x.
      const VectorXd back = (M * y - b).cwiseAbs();
      const VectorXd scale = M.cwiseAbs() * y.cwiseAbs() + b.cwiseAbs();
      EXPECT_LT(back.cwiseQuotient(scale).maxCoeff(), 1e-12);
      // And the dense LU's joints and (pose, t): they agree to
      // 1e-13 of their size here (round-off times cond of the equilibrated
      // M); 1e-10 allows 1000x.
      const VectorXd yd = M.partialPivLu().solve(b);
      const int nt = 3 * p.layout().np;
      EXPECT_LT((y.head(nt) - yd.head(nt)).lpNorm<Eigen::Infinity>(), 1e-10 * yd.head(nt).lpNorm<Eigen::Infinity>());
      EXPECT_LT((y.tail(4) - yd.tail(4)).lpNorm<Eigen::Infinity>(), 1e-10 * yd.tail(4).lpNorm<Eigen::Infinity>());
    }
  }
  // Straight, parallel strips at home: the tip wrenches are not determined,
  // M is singular, and so is the reduced system.
  auto m = default_manipulator();
  const StraightConfiguration home = straight_configuration(m->model);
  ForwardEquilibrium p(m, home.inputs, Wrench::Zero());
  ForwardData d = p.make_data();
  const VectorXd x = p.straight_state(home.pose);
  VectorXd r;
  ASSERT_TRUE(p.evaluate(x, &r, nullptr, d));
  const int N = p.layout().size();
  VectorXd e_t = VectorXd::Zero(N + 1);
  e_t(N) = 1.0;
  const VectorXd g_t = p.input_derivative(x, du, d);
  BorderedFactor f;
  ASSERT_TRUE(f.compute(p, d, x, g_t, e_t, 1e-12));
  EXPECT_TRUE(f.singular());
  EXPECT_EQ(f.det_sign(), 0);
  // A consistent right-hand side (b = M y0) is still solved: the
  // minimum-norm answer in the reduced unknowns is a solution, to
  // round-off row by row (1e-12, as above).
  Eigen::MatrixXd Jx;
  ASSERT_TRUE(p.evaluate(x, &r, &Jx, d));
  const Eigen::MatrixXd M = dense_bordered(Jx, g_t, e_t);
  VectorXd y0(N + 1);
  for (int i = 0; i <= N; ++i) y0(i) = std::sin(0.7 * i + 0.1);
  const VectorXd b = M * y0;
  const VectorXd y = f.solve(b);
  ASSERT_TRUE(y.allFinite());
  const VectorXd back = (M * y - b).cwiseAbs();
  const VectorXd scale = M.cwiseAbs() * y.cwiseAbs() + b.cwiseAbs();
  EXPECT_LT(back.cwiseQuotient(scale).maxCoeff(), 1e-12);
  EXPECT_GT((y - y0).norm(), 1e-6 * y0.norm());  // another solution: M is singular
}

TEST(Path, CompressiveRampFindsFoldAndSnaps) {
  if (!has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  auto m = default_manipulator();
  ForwardResult start = start_at(m, kFoldInputs, Wrench::Zero());
  ASSERT_TRUE(start.analysis.stable);
  PathOptions opt;
  const PathResult r = follow_path(m, start, kFoldInputs, kFoldEndLoad, opt);
  ASSERT_TRUE(r.converged()) << r.message();

  // Exactly one fold, then the snap at it.
  ASSERT_EQ(r.events.size(), 2u) << r.message();
  const PathEvent& fold = r.events[0];
  const PathEvent& snap = r.events[1];
  ASSERT_EQ(fold.type, PathEventType::kFold);
  ASSERT_EQ(snap.type, PathEventType::kSnap);
  // The message reports the fold's margin: zero there to the bracket
  // (1e-7 in s, times a slope of O(10) N m/rad per unit s; measured
  // -4.8e-11).
  EXPECT_NE(snap.message.find("from the fold (stability margin "), std::string::npos) << snap.message;
  EXPECT_LT(std::abs(fold.stability_margin), 1e-6);
  EXPECT_EQ(snap.t, fold.t);
  EXPECT_TRUE(snap.load.isApprox(fold.load));

  // Against the independent sweep (0.01 N steps: the fold is bracketed to 0.1 %).
  const double step = 0.01;
  const double last_stable = sweep_last_stable_fy(m, start, step);
  const double sweep_fold = last_stable - 0.5 * step;
  std::printf("fold: t = %.9f, fy = %.6f N (sweep: stable down to %.3f N, fold ~ %.4f N), margin %.3g\n", fold.t,
              fold.load(1), last_stable, sweep_fold, fold.stability_margin);
  EXPECT_NEAR(fold.load(1), sweep_fold, 0.01 * std::abs(sweep_fold));
  // The sweep found stable equilibria down to last_stable: the fold cannot come before.
  EXPECT_LE(fold.load(1), last_stable + 1e-9);
  EXPECT_NEAR(fold.load(0), 0.0, 1e-15);
  EXPECT_NEAR(fold.inputs(1), 0.02, 1e-15);

  // The fold point: the maximum of t on its branch, with dt/ds and the margin ~ 0.
  int fold_index = -1;
  for (size_t i = 0; i < r.points.size(); ++i)
    if (r.points[i].event == 0) fold_index = static_cast<int>(i);
  ASSERT_GE(fold_index, 2);
  const PathPoint& fp = r.points[fold_index];
  EXPECT_EQ(fp.branch, 0);
  EXPECT_LT(std::abs(fp.dt_ds), 1e-6);
  for (int i = 0; i < fold_index; ++i) {
    EXPECT_EQ(r.points[i].branch, 0);
    EXPECT_TRUE(r.points[i].stable) << "point " << i;
    EXPECT_LT(r.points[i].t, fold.t) << "point " << i;
    if (i > 0) {
      EXPECT_GT(r.points[i].t, r.points[i - 1].t);
    }
  }
  // The margin falls to zero linearly in s at a fold: located to
  // event_tolerance in s, it is zero to |dm/ds| * event_tolerance (x10 for
  // the slope's own variation over the last step).
  const PathPoint& a = r.points[fold_index - 2];
  const PathPoint& b = r.points[fold_index - 1];
  const double slope = std::abs((b.stability_margin - a.stability_margin) / (b.s - a.s));
  EXPECT_LT(std::abs(fold.stability_margin), 10 * slope * opt.event_tolerance + 1e-12)
      << "slope " << slope;
  EXPECT_NEAR(fold.stability_margin, fp.stability_margin, 0.0);
  // And it is an equilibrium there.
  EXPECT_LE(residual_inf(m, fold.inputs, fold.load, fold.state), 1e-10);

  // The snap target: recomputed independently, a stable equilibrium at the
  // fold's inputs and load, far from the pre-fold branch, lower in energy.
  ForwardSolveOptions fo;
  fo.solver = "newton-dense";
  fo.guess_state = snap.state;
  const ForwardResult target = solve_forward(m, snap.inputs, snap.load, fo);
  ASSERT_TRUE(target.report.converged()) << target.report.message;  // converged and stable
  EXPECT_GT(target.analysis.stability_margin, 0.05);
  EXPECT_NEAR(target.analysis.stability_margin, snap.stability_margin, 1e-8);
  EXPECT_LT((target.shape->pose - snap.pose).norm(), 1e-9);
  EXPECT_TRUE(snap.from_pose.isApprox(fold.pose));
  double nearest = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= fold_index; ++i) nearest = std::min(nearest, (r.points[i].pose - snap.pose).norm());
  EXPECT_GT(nearest, 0.05) << "the snap target is on the pre-fold branch";
  EXPECT_LT(snap.energy_change, 0.0);

  // After the snap: the new branch, stable, up to t = 1.
  ASSERT_EQ(r.points[fold_index + 1].event, 1);
  for (size_t i = fold_index + 1; i < r.points.size(); ++i) {
    EXPECT_EQ(r.points[i].branch, 1);
    EXPECT_TRUE(r.points[i].stable);
    EXPECT_GE(r.points[i].t, fold.t);
  }
  EXPECT_EQ(r.points.back().t, 1.0);
  ASSERT_TRUE(r.end.has_equilibrium());
  EXPECT_TRUE(r.end.load.isApprox(kFoldEndLoad));
  EXPECT_TRUE(r.end.analysis.stable);
}

// From home (straight strips, a symmetric bifurcation) the drives moved
// inwards: the strips buckle, towards +x or its mirror image. The first
// step is solve_forward from the start's pose, where the two mirror
// images are equally near; the earlier bow pattern wins the tie. When
// round-off decided it the path ended at x = +5.7 mm for n <= 160 and at
// -5.7 mm for n >= 320.
TEST(Path, SymmetricStartTakesTheSameBranchAtEveryResolution) {
  const Inputs home = make_inputs(-0.04, 0.0, 0.0, 0.0, 0.04, 0.0);
  const Inputs inwards = make_inputs(-0.02, 0.0, 0.0, 0.0, 0.02, 0.0);
  std::vector<double> end_x;
  for (int segments : {20, 160, 320}) {
    Model model = default_model();
    model.discretization.segments = segments;
    auto m = make_manipulator(model);
    PathOptions opt;
    const PathResult r = follow_path(m, start_at(m, home, Wrench::Zero()), inwards, Wrench::Zero(), opt);
    ASSERT_TRUE(r.converged()) << "n = " << segments << ": " << r.message();
    end_x.push_back(r.points.back().pose(0));
  }
  // The same side, and the same place to the discretisation's O(1/n)
  // (measured 5.656, 5.723, 5.724 mm).
  for (size_t i = 1; i < end_x.size(); ++i) EXPECT_NEAR(end_x[i], end_x[0], 0.03 * std::abs(end_x[0])) << i;
  EXPECT_GT(std::abs(end_x[0]), 1e-3);  // buckled [m]
}

// The snap does not depend on the discretisation: its pushes along the
// critical mode and the distance that tells a target from the fold state
// are amounts of bending (curvature times strip length), not of one
// joint's angle, and its first side is the one the path was heading to.
// Before, per joint, the pushes bent a strip of 320 segments 16 times as
// far as one of 20: Ipopt's descent ended at another stable equilibrium
// (the platform turned over, 2.4 rad) of 0.16 J MORE potential energy
// than the fold, a state no snap can reach (now refused as well); Newton's
// found no target at n = 1000.
TEST(Path, SnapTargetIsTheSameAtEveryResolution) {
  if (!has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  const Inputs u = make_inputs(-0.05, 0.1, 0.0, 0.0, 0.05, -0.1);  // the CLI's fold-and-snap example
  const Wrench end_load(0.45, -9.0, 0.0);
  struct Run {
    PathResult path;
    const PathEvent* snap = nullptr;
  };
  auto run = [&](int segments, const std::string& snap_solver) {
    Model model = default_model();
    model.discretization.segments = segments;
    auto m = make_manipulator(model);
    PathOptions opt;
    opt.snap_solver = snap_solver;
    Run out{follow_path(m, start_at(m, u, Wrench::Zero()), u, end_load, opt)};
    for (const PathEvent& e : out.path.events)
      if (e.type == PathEventType::kSnap) out.snap = &e;
    return out;
  };
  // Ipopt at n = 1000 takes seconds (README, known limitations): Newton there.
  const Run coarse = run(20, "ipopt"), fine = run(320, "ipopt"), finest = run(1000, "newton");
  for (const Run* r : {&coarse, &fine, &finest}) {
    ASSERT_TRUE(r->path.converged()) << r->path.message();
    ASSERT_NE(r->snap, nullptr) << r->path.message();
    EXPECT_LT(r->snap->energy_change, 0.0) << r->snap->message;
  }
  // The same jump, to the discretisation's O(1/n): the energy drops within
  // 5 % (measured 1.450e-3, 1.4129e-3, 1.4128e-3 J), and the path's end at
  // t = 1 within 1e-3 m and 2e-3 rad between n = 20 and 320 (measured
  // 1.2e-4 m, 2.7e-4 rad; the wrong target ended 0.35 m and 2.3 rad away),
  // within 1e-4 m and rad between 320 and 1000 (measured 4e-7 m, 1e-6 rad).
  EXPECT_NEAR(fine.snap->energy_change, coarse.snap->energy_change, 0.05 * std::abs(coarse.snap->energy_change));
  EXPECT_NEAR(finest.snap->energy_change, fine.snap->energy_change, 0.01 * std::abs(fine.snap->energy_change));
  const Pose coarse_end = coarse.path.points.back().pose, fine_end = fine.path.points.back().pose,
             finest_end = finest.path.points.back().pose;
  EXPECT_LT((fine_end.head<2>() - coarse_end.head<2>()).norm(), 1e-3);
  EXPECT_NEAR(fine_end(2), coarse_end(2), 2e-3);
  EXPECT_LT((finest_end - fine_end).lpNorm<Eigen::Infinity>(), 1e-4);
}

TEST(Path, FoldWithoutSnapEndsInLimit) {
  if (!has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  auto m = default_manipulator();
  ForwardResult start = start_at(m, kFoldInputs, Wrench::Zero());
  PathOptions opt;
  opt.snap = false;
  const PathResult r = follow_path(m, start, kFoldInputs, kFoldEndLoad, opt);
  EXPECT_FALSE(r.converged());
  EXPECT_EQ(r.report.status, SolveStatus::kNoProgress);
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[0].type, PathEventType::kFold);
  EXPECT_EQ(r.events[1].type, PathEventType::kLimit);
  EXPECT_EQ(r.events[1].t, r.events[0].t);  // the end of what could be followed: the fold
  EXPECT_LT(r.events[1].t, 1.0);
  EXPECT_FALSE(r.end.has_equilibrium());
  EXPECT_NE(r.message().find("fold"), std::string::npos) << r.message();

  // A point budget too small for the path: a limit, at the last point.
  opt.snap = true;
  opt.max_points = 10;
  const PathResult short_run = follow_path(m, start, kFoldInputs, kFoldEndLoad, opt);
  EXPECT_EQ(short_run.report.status, SolveStatus::kIterationLimit);
  ASSERT_FALSE(short_run.events.empty());
  EXPECT_EQ(short_run.events.back().type, PathEventType::kLimit);
  EXPECT_LE(static_cast<int>(short_run.points.size()), opt.max_points);
  EXPECT_EQ(short_run.events.back().t, short_run.points.back().t);
}

// At the fold the path locates: the structured smallest eigenpair of the
// reduced Hessian (O(n)) against the dense one's.
TEST(Path, CriticalModeAtTheFoldIsTheDenseReducedHessians) {
  auto m = default_manipulator();
  ForwardResult start = start_at(m, kFoldInputs, Wrench::Zero());
  PathOptions opt;
  opt.snap = false;
  opt.snap_solver = "newton";
  const PathResult r = follow_path(m, start, kFoldInputs, kFoldEndLoad, opt);
  ASSERT_FALSE(r.events.empty());
  const PathEvent& fold = r.events[0];
  ASSERT_EQ(fold.type, PathEventType::kFold);
  ForwardEquilibrium p(m, fold.inputs, fold.load);
  const EnergyEquilibrium energy(m, fold.inputs, fold.load);
  const VectorXd xe = energy_variables(p, fold.state);
  const Multipliers lambda = tip_multipliers(p, fold.state);
  const DenseReduced dense = dense_reduced(energy, xe, lambda);
  EnergyData d = energy.make_data();
  energy.evaluate_constraints(xe, nullptr, d);
  ReducedEnergyHessian reduced;
  ASSERT_TRUE(reduced.prepare(energy, xe, lambda, d));
  // A fold: the smallest eigenvalue is 0 to the location's accuracy (6e-13
  // of a bound of 33 here), the next one well apart (0.8).
  EXPECT_LT(std::abs(dense.eigenvalues(0)), 1e-9 * reduced.bound());
  EXPECT_GT(dense.eigenvalues(1), 1e-2 * reduced.bound());
  VectorXd mode;
  double eigenvalue = 0;
  ASSERT_TRUE(reduced.smallest_eigenpair(&mode, &eigenvalue));
  // As in test_reduced_energy_hessian.cpp: the Rayleigh quotient to 1e-8
  // of the bound, the mode to 1e-6 in |cos|.
  EXPECT_NEAR(eigenvalue, dense.eigenvalues(0), 1e-8 * reduced.bound());
  EXPECT_GE(std::abs(mode.dot(dense.modes.col(0))), 1 - 1e-6);
}

TEST(Path, EventFreeInputAndLoadPathReachesTheEnd) {
  if (!has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  // A bent, loaded configuration moved in all six inputs and the load.
  auto m = default_manipulator();
  const Inputs u0 = make_inputs(-0.06, 0.3, 0.0, 0.1, 0.05, -0.2);
  const Inputs u1 = make_inputs(-0.03, 0.1, 0.01, 0.0, 0.06, -0.1);
  const Wrench F0(1.0, -2.0, 0.05), F1(0.5, -1.0, 0.0);
  ForwardResult start = start_at(m, u0, F0);
  PathOptions opt;
  const auto t0 = std::chrono::steady_clock::now();
  const PathResult r = follow_path(m, start, u1, F1, opt);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.converged()) << r.message();
  EXPECT_TRUE(r.events.empty()) << r.message();
  ASSERT_GE(r.points.size(), 10u);
  const double per_point_ms = 1e3 * seconds / r.points.size();
  std::printf("event-free path, n = 20: %zu points, %d corrector iterations, %.3f ms per point\n", r.points.size(),
              r.report.iterations, per_point_ms);
  RecordProperty("ms_per_point", std::to_string(per_point_ms));

  for (size_t i = 0; i < r.points.size(); ++i) {
    const PathPoint& p = r.points[i];
    EXPECT_TRUE(p.stable) << "point " << i;
    EXPECT_GT(p.stability_margin, 0.0) << "point " << i;
    if (i > 0) {
      EXPECT_GT(p.t, r.points[i - 1].t) << "point " << i;
    }
    EXPECT_TRUE(p.inputs.isApprox(u0 + p.t * (u1 - u0)));
    EXPECT_TRUE(p.load.isApprox(F0 + p.t * (F1 - F0)));
    EXPECT_LE(residual_inf(m, p.inputs, p.load, p.state), 1e-10) << "point " << i;
  }
  // The margin of a point is the analysis' (spot check, independently recomputed).
  const PathPoint& mid = r.points[r.points.size() / 2];
  EXPECT_NEAR(analyze_forward_state(ForwardEquilibrium(m, mid.inputs, mid.load), mid.state).stability_margin,
              mid.stability_margin, 1e-12);
  EXPECT_EQ(r.points.front().t, 0.0);
  EXPECT_EQ(r.points.back().t, 1.0);

  // The end equals solve_forward restarted from it...
  ASSERT_TRUE(r.end.has_equilibrium());
  ASSERT_TRUE(r.end.report.converged()) << r.end.report.message;
  EXPECT_TRUE(r.end.inputs.isApprox(u1));
  ForwardSolveOptions fo;
  fo.guess_state = r.end.state;
  const ForwardResult again = solve_forward(m, u1, F1, fo);
  ASSERT_TRUE(again.report.converged()) << again.report.message;
  EXPECT_LT((again.shape->pose - r.end.shape->pose).lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_NEAR(again.analysis.stability_margin, r.end.analysis.stability_margin, 1e-9);

  // ...and an independent natural-parameter sweep (Newton from the previous
  // solution in t steps of 0.01) reaches the same equilibrium: the path did
  // not jump to another branch. Both are converged to |r|_inf <= 1e-10 at a
  // regular, stable point (compliance O(1e-2) m/N): poses agree to ~1e-11.
  ForwardEquilibrium p(m, u0, F0);
  std::unique_ptr<ForwardBackend> newton = make_forward_backend("newton");
  VectorXd x = start.state;
  for (int k = 1; k <= 100; ++k) {
    const double t = k / 100.0;
    p.set_inputs(u0 + t * (u1 - u0));
    p.set_load(F0 + t * (F1 - F0));
    ASSERT_TRUE(newton->solve(p, &x).converged()) << "sweep step " << k;
  }
  EXPECT_LT((x.segment<3>(p.layout().pose()) - r.end.shape->pose).lpNorm<Eigen::Infinity>(), 1e-9);
}

TEST(Path, SymmetricSwayBucklingIsABranchPoint) {
  if (!has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  // Home with axial compliance (so the straight strips' axial forces are
  // determined and the straight branch is regular) under a compressive
  // dead load: the straight, symmetric branch goes on through the sway
  // buckling load 3 pi^2 EI / L^2 (a pitchfork): stability is lost without
  // a fold.
  Model model = default_model();
  model.discretization.axial_compliance = true;
  auto m = make_manipulator(model);
  const Inputs home = make_inputs(-0.04, 0.0, 0.0, 0.0, 0.04, 0.0);
  ForwardResult start = start_at(m, home, Wrench::Zero());
  ASSERT_TRUE(start.analysis.stable);
  const PathResult r = follow_path(m, start, home, kFoldEndLoad, PathOptions{});
  ASSERT_TRUE(r.converged()) << r.message();
  ASSERT_EQ(r.events.size(), 1u) << r.message();
  const PathEvent& bp = r.events[0];
  EXPECT_EQ(bp.type, PathEventType::kBranchPoint);
  const double EI = model.strips[0].bending_stiffness(), L = model.strips[0].length;
  const double euler = 3 * M_PI * M_PI * EI / (L * L);
  std::printf("branch point: fy = %.6f N, 3 pi^2 EI / L^2 = %.6f N, margin %.3g\n", bp.load(1), euler,
              bp.stability_margin);
  // The n-R linkage converges to the elastica as O(1/n^2): 0.2 % at n = 20.
  EXPECT_NEAR(-bp.load(1), euler, 0.01 * euler);
  EXPECT_LT(std::abs(bp.stability_margin), 1e-5);  // slope ~ 10 per unit s, located to 1e-7
  // Still the symmetric straight state, stable before, unstable after.
  EXPECT_LT(std::abs(bp.pose(0)), 1e-9);
  bool passed = false;
  for (const PathPoint& p : r.points) {
    if (p.event == 0) {
      passed = true;
      EXPECT_GT(p.dt_ds, 0.1);  // no fold
      continue;
    }
    EXPECT_EQ(p.stable, !passed) << "t = " << p.t;
  }
  EXPECT_FALSE(r.end.analysis.stable);
  EXPECT_EQ(r.end.report.status, SolveStatus::kUnstable);

  // The sign test itself, on the points either side of the located branch
  // point: bordered by the row dt, det M = +-det J_x, whose sign flips where
  // one eigenvalue of J_x crosses zero. The O(n) factor's determinant sign
  // flips there, as the dense M's does.
  int k = 0;
  while (k < static_cast<int>(r.points.size()) && r.points[k].event != 0) ++k;
  ASSERT_GT(k, 0);
  ASSERT_LT(k + 1, static_cast<int>(r.points.size()));
  int signs[2] = {0, 0};
  for (const int side : {0, 1}) {
    const PathPoint& pt = r.points[side == 0 ? k - 1 : k + 1];
    SCOPED_TRACE("t = " + std::to_string(pt.t));
    ForwardEquilibrium p(m, home, pt.load);
    ForwardData d = p.make_data();
    const int N = p.layout().size();
    Eigen::MatrixXd Jx, Ju;
    VectorXd res;
    ASSERT_TRUE(p.evaluate_at(home, pt.state, &res, &Jx, &Ju, d));
    const VectorXd g_t = p.load_jacobian(pt.state) * kFoldEndLoad;  // d/dt of the load t F1
    VectorXd e_t = VectorXd::Zero(N + 1);
    e_t(N) = 1.0;
    const Eigen::MatrixXd M = dense_bordered(Jx, g_t, e_t);
    BorderedFactor f;
    ASSERT_TRUE(f.compute(p, d, pt.state, g_t, e_t, 1e-12));
    ASSERT_FALSE(f.singular());
    signs[side] = f.det_sign();
    EXPECT_EQ(signs[side], dense_det_sign(M));
  }
  EXPECT_EQ(signs[0], -signs[1]);
}

TEST(Path, SingularStartAtHome) {
  if (!has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  // Home: parallel straight strips, the singular point of docs/model.md §14 (the
  // axial forces are not determined; moving the outer drives apart is a
  // bifurcation, the middle strip must bow one way or the other). The path
  // must still leave it: first by a natural-parameter step, then onwards.
  auto m = default_manipulator();
  const Inputs home = make_inputs(-0.04, 0.0, 0.0, 0.0, 0.04, 0.0);
  const Inputs spread = make_inputs(-0.06, 0.0, 0.0, 0.0, 0.06, 0.0);
  ForwardResult start = start_at(m, home, Wrench::Zero());
  ASSERT_FALSE(start.analysis.wrenches_unique);
  const PathResult r = follow_path(m, start, spread, Wrench::Zero(), PathOptions{});
  ASSERT_TRUE(r.converged()) << r.message();
  EXPECT_NE(r.message().find("singular"), std::string::npos) << r.message();
  EXPECT_TRUE(r.events.empty()) << r.message();
  for (size_t i = 0; i < r.points.size(); ++i) {
    EXPECT_TRUE(r.points[i].stable) << "point " << i;
    if (i > 0) {
      EXPECT_GT(r.points[i].t, r.points[i - 1].t);
    }
    EXPECT_LE(residual_inf(m, r.points[i].inputs, r.points[i].load, r.points[i].state), 1e-10) << "point " << i;
  }
  // The middle strip has bowed (a working mode was chosen), the platform lowered.
  ASSERT_TRUE(r.end.has_equilibrium());
  EXPECT_NE(r.end.shape->bending[1], 0);
  EXPECT_LT(r.end.shape->pose(1), 0.25 - 1e-4);
  // The end is an equilibrium solve_forward agrees with.
  ForwardSolveOptions fo;
  fo.guess_state = r.end.state;
  const ForwardResult again = solve_forward(m, spread, Wrench::Zero(), fo);
  ASSERT_TRUE(again.report.converged()) << again.report.message;
  EXPECT_LT((again.shape->pose - r.end.shape->pose).lpNorm<Eigen::Infinity>(), 1e-9);
}

TEST(PathOptions, BadOptionsAreRefusedNamingTheValue) {
  struct Case {
    std::string field, value;
    void (*set)(PathOptions&);
  };
  const std::vector<Case> cases{
      {"steps", "0", [](PathOptions& o) { o.steps = 0; }},
      {"initial_step", "-0.1", [](PathOptions& o) { o.initial_step = -0.1; }},
      {"max_step", "nan", [](PathOptions& o) { o.max_step = std::nan(""); }},
      {"min_step", "0", [](PathOptions& o) { o.min_step = 0; }},
      {"corrector_tolerance", "2", [](PathOptions& o) { o.corrector_tolerance = 2; }},
      {"max_corrector_iterations", "0", [](PathOptions& o) { o.max_corrector_iterations = 0; }},
      {"max_turn", "3", [](PathOptions& o) { o.max_turn = 3; }},
      {"event_tolerance", "-1e-07", [](PathOptions& o) { o.event_tolerance = -1e-7; }},
      {"event_tolerance", "0.5", [](PathOptions& o) { o.event_tolerance = 0.5; }},
      {"max_points", "1", [](PathOptions& o) { o.max_points = 1; }},
      {"time_limit_s", "-5", [](PathOptions& o) { o.time_limit_s = -5; }},
      {"snap_min_distance", "0", [](PathOptions& o) { o.snap_min_distance = 0; }},
      {"max_step", "0.001", [](PathOptions& o) { o.max_step = 0.001; }},  // below the initial 1/50
  };
  auto m = default_manipulator();
  ForwardResult start = start_at(m, kFoldInputs, Wrench::Zero());
  EXPECT_TRUE(PathOptions{}.validate(nullptr));
  for (const Case& c : cases) {
    PathOptions o;
    c.set(o);
    std::string why;
    EXPECT_FALSE(o.validate(&why)) << c.field;
    EXPECT_NE(why.find(c.field), std::string::npos) << why;
    EXPECT_NE(why.find(c.value), std::string::npos) << why;
    try {
      follow_path(m, start, kFoldInputs, kFoldEndLoad, o);
      ADD_FAILURE() << "follow_path accepted " << c.field << " = " << c.value;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), why);
    }
  }
  // An unknown snap solver, a start without an equilibrium, a non-finite end.
  PathOptions o;
  o.snap_solver = "no-such-solver";
  try {
    follow_path(m, start, kFoldInputs, kFoldEndLoad, o);
    ADD_FAILURE() << "an unknown snap solver was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-solver"), std::string::npos) << e.what();
  }
  EXPECT_THROW(follow_path(m, ForwardResult{}, kFoldInputs, kFoldEndLoad, PathOptions{}), std::invalid_argument);
  Inputs bad = kFoldInputs;
  bad(2) = std::nan("");
  EXPECT_THROW(follow_path(m, start, bad, kFoldEndLoad, PathOptions{}), std::invalid_argument);
  EXPECT_THROW(follow_path(m, start, kFoldInputs, Wrench(0, std::numeric_limits<double>::infinity(), 0), PathOptions{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace ppcm
