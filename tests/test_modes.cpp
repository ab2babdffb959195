// find_modes: every equilibrium found at given inputs and load. Checked by
// the mirror symmetry of what it finds, by an independent finite-difference
// stability test at the modes found, and by the list's own promises
// (converged, distinct, ordered, honest message).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "test_equilibria.hpp"

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/modes.hpp"

namespace ppcm {
namespace {

using test::make_inputs;

// Mirror-symmetric about the y axis (limb 1 <-> limb 3 with q, psi -> -q,
// -psi maps the inputs onto themselves), the outer strips leaning inwards
// (psi_1 = -0.3 tilts strip 1 towards +x). The outer strips' curvature
// shortens their chords, so the platform sits lower than L and the middle
// strip cannot be straight: it bows left or right. A mirror-symmetric
// equilibrium would need a straight middle strip (its shape is its own
// mirror image), i.e. y = L, which the bent outer strips cannot reach. So
// there is none: every equilibrium has a distinct mirror image. find_modes
// finds 2 stable and 4 unstable ones here (3 mirror pairs).
const Inputs kMirrorInputs = make_inputs({-0.04, -0.3, 0.0, 0.0, 0.04, 0.3});

struct Case {
  const char* name;
  Inputs u;
  Wrench load;
};
const std::vector<Case> kCases = {
    {"mirror-symmetric, inward-leaning", kMirrorInputs, Wrench::Zero()},
    {"bent, loaded", make_inputs({-0.06, 0.3, 0.0, 0.1, 0.05, -0.2}), Wrench(1, -2, 0.05)},
    {"bent, unloaded", make_inputs({-0.10, 0.5, -0.01, 0.2, 0.07, 0.1}), Wrench::Zero()},
    {"outer drives inwards", make_inputs({-0.02, 0, 0, 0, 0.02, 0}), Wrench::Zero()},
};

std::shared_ptr<const Manipulator> default_manipulator() {
  static const std::shared_ptr<const Manipulator> m = make_manipulator(default_model());
  return m;
}

ForwardLayout layout() { return ForwardLayout{default_manipulator()->passive_joints_per_limb}; }

Eigen::VectorXd joint_angles(const Eigen::VectorXd& state) { return state.head(3 * layout().np); }

// The mirror image x -> -x of a forward state: limb j <-> limb 3 - j, every
// joint angle and every moment changes sign, so do fx and the pose's x and
// phi. The spatial wrench (f, m_O) of the forward layout mirrors the same
// way as a wrench about the tip: (fx, fy, m) -> (-fx, fy, -m).
Eigen::VectorXd mirrored_state(const Eigen::VectorXd& x) {
  const ForwardLayout L = layout();
  Eigen::VectorXd y(x.size());
  for (int j = 0; j < kNumLimbs; ++j) {
    y.segment(L.theta(j), L.np) = -x.segment(L.theta(2 - j), L.np);
    const Eigen::Vector3d F = x.segment<3>(L.wrench(2 - j));
    y.segment<3>(L.wrench(j)) = Eigen::Vector3d(-F(0), F(1), -F(2));
  }
  const Eigen::Vector3d p = x.segment<3>(L.pose());
  y.segment<3>(L.pose()) = Eigen::Vector3d(-p(0), p(1), -p(2));
  return y;
}

double residual_inf(const ForwardEquilibrium& problem, const Eigen::VectorXd& x, Eigen::MatrixXd* J = nullptr) {
  ForwardData data = problem.make_data();
  Eigen::VectorXd r;
  EXPECT_TRUE(problem.evaluate(x, &r, J, data));
  return r.lpNorm<Eigen::Infinity>();
}

// The reduced Hessian of the Lagrangian V - lambda . c on the tangent space
// of the closure constraints, by central differences of the Lagrangian's
// gradient (the energy form's exact gradient and constraint Jacobian, not
// its Hessian), Z an orthonormal basis of the constraint Jacobian's null
// space (SVD). Its eigenvalues, ascending. Also returns |grad L|_inf, the
// stationarity of the point with the tip wrenches as multipliers.
struct ReducedHessian {
  Eigen::VectorXd eigenvalues;
  double stationarity = 0.0;
  double smallest_constraint_singular_value = 0.0;
};

ReducedHessian finite_difference_reduced_hessian(const Inputs& u, const Wrench& load, const Eigen::VectorXd& state) {
  const auto man = default_manipulator();
  const ForwardEquilibrium fwd(man, u, load);
  const EnergyEquilibrium energy(man, u, load);
  const Eigen::VectorXd x = energy_variables(fwd, state);
  const Multipliers lambda = tip_multipliers(fwd, state);
  EnergyData data = energy.make_data();
  auto constraint_jacobian = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd c;
    EXPECT_TRUE(energy.evaluate_constraints(v, &c, data));
    Eigen::MatrixXd A;
    energy.constraint_jacobian(data, &A);
    return A;
  };
  auto lagrangian_gradient = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd g;
    energy.energy_gradient(v, &g);
    return Eigen::VectorXd(g - constraint_jacobian(v).transpose() * lambda);
  };
  const int N = static_cast<int>(x.size());
  // h = 1e-6: truncation O(h^2 |d^4 L|) ~ 1e-11, round-off
  // O(eps |grad L terms| / h) ~ 1e-16 * 10 / 1e-6 = 1e-9 per entry.
  const double h = 1e-6;
  Eigen::MatrixXd H(N, N);
  for (int k = 0; k < N; ++k) {
    Eigen::VectorXd xp = x, xm = x;
    xp(k) += h;
    xm(k) -= h;
    H.col(k) = (lagrangian_gradient(xp) - lagrangian_gradient(xm)) / (2 * h);
  }
  H = 0.5 * (H + H.transpose()).eval();
  const Eigen::MatrixXd A = constraint_jacobian(x);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const int m = EnergyLayout::kNumConstraints;
  const Eigen::MatrixXd Z = svd.matrixV().rightCols(N - m);
  ReducedHessian out;
  out.smallest_constraint_singular_value = svd.singularValues()(m - 1);
  out.eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Z.transpose() * H * Z).eigenvalues();
  out.stationarity = lagrangian_gradient(x).lpNorm<Eigen::Infinity>();
  return out;
}

TEST(Modes, FindsBothMirrorImageStableModes) {
  const auto man = default_manipulator();
  const ModesResult r = find_modes(man, kMirrorInputs, Wrench::Zero(), ModesOptions{});
  ASSERT_TRUE(r.found()) << r.message;
  // Exactly two stable equilibria: the middle strip bowing left or right.
  ASSERT_EQ(r.num_stable(), 2) << r.message;
  const ForwardResult& a = r.modes[0];
  const ForwardResult& b = r.modes[1];
  ASSERT_TRUE(a.analysis.stable && b.analysis.stable);
  const Pose pa = a.shape->pose, pb = b.shape->pose;
  // Not one symmetric state found twice: x and phi are far from 0 (1.3 mm
  // and 1.8 mrad here) compared with the 1e-10 below.
  EXPECT_GT(std::abs(pa(0)), 1e-4);
  EXPECT_GT(std::abs(pa(2)), 1e-4);

  // The tolerance 1e-10. A state with residual r lies within |J^-1 r| of
  // the exact equilibrium. Here the pose rows of J^-1 have an inf-norm of
  // ~32 (m or rad per unit residual), so the bare criterion |r|_inf <= 1e-10
  // would only give 3e-9; the poses agree to 1e-10 because the residuals
  // reached are ~1e-15 (Newton's last step is quadratic). Checked: the
  // bound |P|_inf (r_a + r_b) for the pose, and likewise for the joint
  // angles (rows ~42) and the spatial tip wrenches (rows ~1.6e3), is below
  // the tolerance used for each.
  const ForwardEquilibrium problem(man, kMirrorInputs, Wrench::Zero());
  Eigen::MatrixXd J;
  const double ra = residual_inf(problem, a.state, &J), rb = residual_inf(problem, b.state);
  EXPECT_LE(ra, 1e-10);
  EXPECT_LE(rb, 1e-10);
  const Eigen::MatrixXd Jinv = J.fullPivLu().inverse();
  const auto bound = [&](int row, int rows) {
    return Jinv.middleRows(row, rows).cwiseAbs().rowwise().sum().maxCoeff() * (ra + rb);
  };
  EXPECT_LT(bound(layout().pose(), 3), 1e-10);
  EXPECT_LT(bound(0, 3 * layout().np), 1e-9);
  EXPECT_LT(bound(layout().wrench(0), 9), 1e-8);

  // Mirroring a gives b.
  EXPECT_NEAR(pb(0), -pa(0), 1e-10);
  EXPECT_NEAR(pb(1), pa(1), 1e-10);
  EXPECT_NEAR(pb(2), -pa(2), 1e-10);
  for (int j = 0; j < kNumLimbs; ++j) {
    EXPECT_NE(a.shape->bending[j], 0);
    EXPECT_EQ(b.shape->bending[j], -a.shape->bending[2 - j]) << "limb " << j + 1;
  }
  // The shapes too (1e-9, see the bound above).
  const Eigen::VectorXd ma = mirrored_state(a.state);
  EXPECT_LT((joint_angles(ma) - joint_angles(b.state)).lpNorm<Eigen::Infinity>(), 1e-9);
  // Tip wrenches about the tip (N, N m), 1e-8 as bounded above for the
  // spatial ones (the moment about the tip adds |p| |df| with |p| < 0.3 m).
  for (int j = 0; j < kNumLimbs; ++j) {
    const Wrench& fa = a.shape->tip_wrenches[2 - j];
    const Wrench& fb = b.shape->tip_wrenches[j];
    EXPECT_NEAR(fb(0), -fa(0), 1e-8) << "limb " << j + 1;
    EXPECT_NEAR(fb(1), fa(1), 1e-8) << "limb " << j + 1;
    EXPECT_NEAR(fb(2), -fa(2), 1e-8) << "limb " << j + 1;
  }
  // Equal energy (J; V is stationary, so a 1e-10 state error enters it to
  // second order) and equal stability margin.
  EXPECT_NEAR(a.shape->energy, b.shape->energy, 1e-12);
  EXPECT_NEAR(a.analysis.stability_margin, b.analysis.stability_margin, 1e-8);

  // The unstable ones come in mirror pairs too: each one's mirror image is
  // in the list (there is no symmetric equilibrium, see kMirrorInputs).
  for (size_t i = 2; i < r.modes.size(); ++i) {
    const Eigen::VectorXd m = mirrored_state(r.modes[i].state);
    const bool found = std::any_of(r.modes.begin(), r.modes.end(), [&](const ForwardResult& o) {
      return same_equilibrium(man->model, o.state, m, 2e-7);
    });
    EXPECT_TRUE(found) << "mode " << i + 1 << " has no mirror image in the list";
  }
}

TEST(Modes, GuessPoseReturnsEachStableMode) {
  // solve_forward from the beam-theory shapes at each stable mode's pose
  // must come back to that mode, not to its mirror image (the two poses are
  // only 2.6 mm and 3.7 mrad apart).
  const auto man = default_manipulator();
  const ModesResult r = find_modes(man, kMirrorInputs, Wrench::Zero(), ModesOptions{});
  ASSERT_EQ(r.num_stable(), 2) << r.message;
  for (int i = 0; i < 2; ++i) {
    ForwardSolveOptions o;
    o.guess_pose = r.modes[i].shape->pose;
    const ForwardResult f = solve_forward(man, kMirrorInputs, Wrench::Zero(), o);
    ASSERT_TRUE(f.report.converged()) << "mode " << i + 1 << ": " << f.report.message;
    EXPECT_TRUE(same_equilibrium(man->model, f.state, r.modes[i].state, 2e-7))
        << "mode " << i + 1 << ": from its pose solve_forward reached pose " << f.shape->pose.transpose()
        << ", the mode's pose is " << r.modes[i].shape->pose.transpose();
  }
}

TEST(Modes, StabilityAgreesWithAFiniteDifferenceReducedHessian) {
  // At every mode found on these input sets: ppcm's verdict (Haynsworth
  // blocks of the exact Hessian) against the eigenvalues of the reduced
  // Hessian Z^T (Hess V - sum lambda_i Hess c_i) Z by central differences.
  int unstable = 0, stable = 0;
  for (const Case& c : {kCases[0], kCases[1]}) {
    const ModesResult r = find_modes(default_manipulator(), c.u, c.load, ModesOptions{});
    ASSERT_TRUE(r.found()) << c.name << ": " << r.message;
    for (size_t i = 0; i < r.modes.size(); ++i) {
      const ForwardResult& m = r.modes[i];
      const ReducedHessian rh = finite_difference_reduced_hessian(c.u, c.load, m.state);
      // The closure constraints are independent (rank 9) at these bent
      // states (smallest singular value 2.5e-3 or more, against round-off
      // ~1e-15 in entries of O(1)), so the null-space basis is well defined.
      ASSERT_GT(rh.smallest_constraint_singular_value, 1e-6) << c.name << ", mode " << i + 1;
      // A stationary point with the tip wrenches as multipliers: grad L is
      // the forward residual's joint and platform rows re-expressed (O(1)
      // factors of |r|_inf <= 1e-10).
      EXPECT_LT(rh.stationarity, 1e-8) << c.name << ", mode " << i + 1;
      // FD error per entry ~1e-9, so ~1e-7 on an eigenvalue of the
      // 57 x 57 matrix; the smallest eigenvalues here are 0.4 or more in
      // magnitude, so the sign is decided.
      const double lowest = rh.eigenvalues(0);
      ASSERT_GT(std::abs(lowest), 1e-5) << c.name << ", mode " << i + 1;
      if (m.analysis.stable) {
        ++stable;
        EXPECT_GT(lowest, 0) << c.name << ", mode " << i + 1 << " called stable (margin "
                             << m.analysis.stability_margin << ")";
      } else {
        ++unstable;
        EXPECT_LT(lowest, 0) << c.name << ", mode " << i + 1 << " called unstable (margin "
                             << m.analysis.stability_margin << ")";
      }
    }
  }
  // Both verdicts were put to the test.
  EXPECT_GE(stable, 3);
  EXPECT_GE(unstable, 2);
}

TEST(Modes, ListIsConvergedDistinctAndOrdered) {
  const auto man = default_manipulator();
  for (const Case& c : kCases) {
    ModesOptions o;
    const ModesResult r = find_modes(man, c.u, c.load, o);
    ASSERT_TRUE(r.found()) << c.name << ": " << r.message;
    EXPECT_EQ(r.status, SolveStatus::kConverged);
    ASSERT_EQ(r.found_by.size(), r.modes.size());
    const ForwardEquilibrium problem(man, c.u, c.load);
    for (size_t i = 0; i < r.modes.size(); ++i) {
      const ForwardResult& m = r.modes[i];
      ASSERT_TRUE(m.has_equilibrium()) << c.name << ", mode " << i + 1;
      EXPECT_TRUE(m.report.converged()) << c.name << ", mode " << i + 1 << ": " << m.report.message;
      // Converged by the undeflated residual, recomputed here.
      EXPECT_LE(residual_inf(problem, m.state), 1e-10) << c.name << ", mode " << i + 1;
      // The energy of the list is V of docs/model.md §11, recomputed from theta
      // and the pose (J, round-off of a sum of O(1) terms).
      double V = -c.load.dot(m.state.segment<3>(layout().pose()));
      for (int j = 0; j < kNumLimbs; ++j) {
        const auto th = m.state.segment(layout().theta(j), layout().np);
        V += 0.5 * th.dot(man->chains[j].passive_stiffness.cwiseProduct(th));
      }
      EXPECT_NEAR(m.shape->energy, V, 1e-12) << c.name << ", mode " << i + 1;
      EXPECT_EQ(m.inputs, c.u);
      EXPECT_EQ(m.load, c.load);
      // No duplicates: every pair differs by more than the rule's tolerance,
      // and in fact by far more (the closest pair here: 0.02 rad).
      for (size_t k = 0; k < i; ++k) {
        const double d = (joint_angles(m.state) - joint_angles(r.modes[k].state)).lpNorm<Eigen::Infinity>();
        EXPECT_GT(d, 1e-3) << c.name << ": modes " << k + 1 << " and " << i + 1;
        EXPECT_FALSE(same_equilibrium(man->model, m.state, r.modes[k].state, o.duplicate_tolerance));
      }
      // Stable first, then by increasing energy.
      if (i > 0) {
        const ForwardResult& p = r.modes[i - 1];
        EXPECT_TRUE(p.analysis.stable || !m.analysis.stable) << c.name << ": an unstable mode before a stable one";
        if (p.analysis.stable == m.analysis.stable) {
          EXPECT_LE(p.shape->energy, m.shape->energy) << c.name << ": modes " << i << " and " << i + 1;
        }
      }
    }
    // The message: how many starts, and no claim of completeness.
    EXPECT_NE(r.message.find("from " + std::to_string(r.starts_tried) + " starts"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("not a proof"), std::string::npos) << r.message;
    EXPECT_TRUE(r.deflation_used);
    EXPECT_GT(r.deflated_solves, 0);
    // 8 continuations, then 18 starts per equilibrium found in a round.
    EXPECT_GE(r.starts_tried, 8 + 18 * static_cast<int>(r.modes.size()) - 18) << r.message;
  }
}

TEST(Modes, MirroredInputsOfABentCaseGiveTheMirroredStableModes) {
  // Every stable mode of the bent loaded case, mirrored, is a stable mode of
  // the mirrored inputs and load (x -> -x: limb j <-> 4 - j, (q, psi) ->
  // (-q, -psi), (fx, fy, mz) -> (-fx, fy, -mz)). Poses to 1e-10, as above.
  const Case& c = kCases[1];
  Inputs mu;
  for (int j = 0; j < 3; ++j) {
    mu(2 * (2 - j)) = -c.u(2 * j);
    mu(2 * (2 - j) + 1) = -c.u(2 * j + 1);
  }
  const Wrench mw(-c.load(0), c.load(1), -c.load(2));
  const ModesResult a = find_modes(default_manipulator(), c.u, c.load, ModesOptions{});
  const ModesResult b = find_modes(default_manipulator(), mu, mw, ModesOptions{});
  ASSERT_EQ(a.num_stable(), 2) << a.message;
  ASSERT_EQ(b.num_stable(), a.num_stable()) << b.message;
  for (int i = 0; i < a.num_stable(); ++i) {
    const Pose p = a.modes[i].shape->pose;
    const Pose q = b.modes[i].shape->pose;  // the same energy order
    EXPECT_NEAR(q(0), -p(0), 1e-10);
    EXPECT_NEAR(q(1), p(1), 1e-10);
    EXPECT_NEAR(q(2), -p(2), 1e-10);
  }
}

TEST(Modes, BackendWithoutDeflationStillFindsTheSeededModes) {
  if (!has_forward_backend("ceres")) GTEST_SKIP() << "needs the ceres backend (PPCM_WITH_CERES=OFF)";
  // Ceres cannot deflate: the seeded starts alone, and the message says so.
  const auto man = default_manipulator();
  ModesOptions o;
  o.solver = "ceres";
  const ModesResult r = find_modes(man, kMirrorInputs, Wrench::Zero(), o);
  EXPECT_FALSE(r.deflation_used);
  EXPECT_EQ(r.deflated_solves, 0);
  EXPECT_EQ(r.solver, "ceres");
  EXPECT_NE(r.message.find("deflation was not available"), std::string::npos) << r.message;
  ASSERT_EQ(r.num_stable(), 2) << r.message;
  // The same two stable modes as with `newton` (poses to 1e-9: two
  // backends, each converged to 1e-10 in residual).
  const ModesResult n = find_modes(man, kMirrorInputs, Wrench::Zero(), ModesOptions{});
  ASSERT_EQ(n.num_stable(), 2);
  for (int i = 0; i < 2; ++i) {
    const bool match = std::any_of(n.modes.begin(), n.modes.begin() + 2, [&](const ForwardResult& m) {
      return (m.shape->pose - r.modes[i].shape->pose).lpNorm<Eigen::Infinity>() < 1e-9;
    });
    EXPECT_TRUE(match) << "ceres' stable mode " << i + 1 << " at " << r.modes[i].shape->pose.transpose();
  }
}

TEST(Modes, GuessedStatesAreStarts) {
  // With the continuations alone (no rounds, no deflation) the unstable
  // modes are not found; a guessed state at one of them puts it in the list.
  const auto man = default_manipulator();
  const ModesResult full = find_modes(man, kMirrorInputs, Wrench::Zero(), ModesOptions{});
  ASSERT_GT(full.modes.size(), 2u) << full.message;
  const ForwardResult& unstable = full.modes.back();
  ASSERT_FALSE(unstable.analysis.stable);

  ModesOptions o;
  o.max_rounds = 0;
  o.use_deflation = false;
  const ModesResult seeds = find_modes(man, kMirrorInputs, Wrench::Zero(), o);
  EXPECT_EQ(seeds.starts_tried, 8);
  EXPECT_NE(seeds.message.find("deflation was switched off"), std::string::npos) << seeds.message;
  const auto has = [&](const ModesResult& r) {
    return std::any_of(r.modes.begin(), r.modes.end(),
                       [&](const ForwardResult& m) { return same_equilibrium(man->model, m.state, unstable.state, 2e-7); });
  };
  EXPECT_FALSE(has(seeds));
  o.guess_states = {unstable.state};
  const ModesResult guessed = find_modes(man, kMirrorInputs, Wrench::Zero(), o);
  EXPECT_EQ(guessed.starts_tried, 9);
  EXPECT_TRUE(has(guessed));
  const auto it = std::find(guessed.found_by.begin(), guessed.found_by.end(), "guessed state 1");
  EXPECT_NE(it, guessed.found_by.end());
}

// The list does not depend on the discretisation: the duplicate rule and
// the deflation's distance are in curvature change times strip length, not
// in rad per joint (a joint spans 1/n of its strip).
TEST(Modes, TheSameEquilibriaAtEveryResolution) {
  auto at = [](int segments, const Inputs& u) {
    Model model = default_model();
    model.discretization.segments = segments;
    return find_modes(make_manipulator(model), u, Wrench::Zero(), ModesOptions{});
  };
  // The docs' example: with weight 1 per joint the deflation stayed on far
  // from every root and found 4 equilibria at n = 20, 6 at n = 320.
  const ModesResult coarse = at(20, kMirrorInputs), fine = at(320, kMirrorInputs);
  ASSERT_EQ(coarse.modes.size(), fine.modes.size()) << coarse.message << "\n" << fine.message;
  EXPECT_GE(coarse.modes.size(), 6u) << coarse.message;  // as docs/cli.md shows
  EXPECT_EQ(coarse.num_stable(), fine.num_stable());
  // Stability and energy in the list's order, the energies within the
  // discretisation's O(1/n) (measured: 0.6 %, 1.1 %, 1.3 % for the three
  // mirror pairs; which of a pair comes first may differ, their energies
  // are equal).
  for (size_t i = 0; i < coarse.modes.size(); ++i) {
    EXPECT_EQ(coarse.modes[i].analysis.stable, fine.modes[i].analysis.stable) << "mode " << i + 1;
    EXPECT_NEAR(fine.modes[i].shape->energy, coarse.modes[i].shape->energy, 0.03 * coarse.modes[i].shape->energy)
        << "mode " << i + 1;
  }
  // Two mirror-image stable modes 0.05 mm of outer-drive offset from the
  // symmetric bifurcation at home: 1.9e-4 rad per joint apart at n = 20,
  // 6e-6 at n = 640, where the rule of 1e-5 rad per joint merged them.
  const Inputs near_home = make_inputs({-0.03995, 0.0, 0.0, 0.0, 0.03995, 0.0});
  const ModesResult finest = at(640, near_home);
  EXPECT_EQ(finest.num_stable(), 2) << finest.message;
  EXPECT_EQ(at(20, near_home).num_stable(), 2);
}

// Under a heavy compressive load at home the seeds find only the straight
// saddle; the stable equilibria (the platform turned over, 2.6 rad, either
// way) are where the energy falls from it. The descent starts find both:
// one is the equilibrium solve_forward reaches (which descends from the
// saddle too), to 1e-8, the other its mirror image.
TEST(Modes, DescentFromASaddleFindsTheStableStateBeyondIt) {
  const auto man = default_manipulator();
  const Inputs home = make_inputs({-0.04, 0.0, 0.0, 0.0, 0.04, 0.0});
  const Wrench load(0.0, -15.0, 0.0);
  const ModesResult r = find_modes(man, home, load, ModesOptions{});
  ASSERT_EQ(r.num_stable(), 2) << r.message;
  for (int i = 0; i < 2; ++i) {
    EXPECT_NE(r.found_by[i].find("energy descent from mode"), std::string::npos) << r.found_by[i];
    EXPECT_GT(std::abs(r.modes[i].shape->pose(2)), 2.0);  // turned over
  }
  const Pose a = r.modes[0].shape->pose, b = r.modes[1].shape->pose;
  EXPECT_NEAR(a(0), -b(0), 1e-9);  // mirror images
  EXPECT_NEAR(a(1), b(1), 1e-9);
  EXPECT_NEAR(a(2), -b(2), 1e-9);
  const ForwardResult f = solve_forward(man, home, load, ForwardSolveOptions{});
  ASSERT_TRUE(f.report.converged()) << f.report.message;
  EXPECT_TRUE(same_equilibrium(man->model, f.state, r.modes[0].state, 2e-7) ||
              same_equilibrium(man->model, f.state, r.modes[1].state, 2e-7))
      << "forward's pose " << f.shape->pose.transpose() << " is not in the list";
  // And the saddle is still listed, unstable.
  EXPECT_TRUE(std::any_of(r.modes.begin(), r.modes.end(), [](const ForwardResult& m) { return !m.analysis.stable; }));
}

// With axial springs (EA/l about 5e7 EI/l at n = 20) the strips barely
// stretch, so the equilibria are the inextensible ones, barely moved. The
// continuation from the straight configuration used to follow straight,
// stretched strips there (the middle one compressed by 300 N) and stall
// at |r| ~ 5e-10, for every bow: no equilibrium at all was found.
TEST(Modes, AxialComplianceFindsTheInextensibleEquilibriaBarelyMoved) {
  const Inputs u = make_inputs({-0.05, 0.1, 0.0, 0.0, 0.05, -0.1});
  Model model = default_model();
  const ModesResult inextensible = find_modes(make_manipulator(model), u, Wrench::Zero(), ModesOptions{});
  model.discretization.axial_compliance = true;
  const auto axial_manipulator = make_manipulator(model);
  const ModesResult axial = find_modes(axial_manipulator, u, Wrench::Zero(), ModesOptions{});
  ASSERT_EQ(inextensible.modes.size(), 4u) << inextensible.message;
  ASSERT_EQ(axial.modes.size(), 4u) << axial.message;
  EXPECT_EQ(axial.num_stable(), 2);
  // Each axial equilibrium next to an inextensible one of the same
  // stability: poses within 1e-4 (measured 6e-6 m; distinct equilibria
  // here are 5e-3 m apart), energies within 1 % (measured 0.2 %).
  for (const ForwardResult& a : axial.modes) {
    const auto near = std::find_if(inextensible.modes.begin(), inextensible.modes.end(), [&](const ForwardResult& b) {
      return b.analysis.stable == a.analysis.stable &&
             (b.shape->pose - a.shape->pose).lpNorm<Eigen::Infinity>() < 1e-4;
    });
    ASSERT_NE(near, inextensible.modes.end()) << "axial pose " << a.shape->pose.transpose();
    EXPECT_NEAR(a.shape->energy, near->shape->energy, 0.01 * near->shape->energy);
  }
  // solve_forward takes the same continuation, not the fallback descent.
  const ForwardResult f = solve_forward(axial_manipulator, u, Wrench::Zero(), ForwardSolveOptions{});
  ASSERT_TRUE(f.report.converged()) << f.report.message;
  EXPECT_NE(f.report.message.find("(inextensible strips)"), std::string::npos) << f.report.message;
  // One of the two stable modes, by the list's own duplicate rule.
  const double same = ModesOptions{}.duplicate_tolerance;
  EXPECT_TRUE(same_equilibrium(model, f.state, axial.modes[0].state, same) ||
              same_equilibrium(model, f.state, axial.modes[1].state, same));
}

// Where every continuation stalls (at a fold on the way to a load near
// the fold-and-snap example's), the cold starts at the asked load begin
// the search; it found nothing here while they were only solved deflated.
// The stable state is the one solve_forward's fallback descent reaches.
TEST(Modes, SearchBeginsAtTheColdStartsWhereEveryContinuationStalls) {
  const auto man = default_manipulator();
  const Inputs u = make_inputs({-0.05, 0.1, 0.0, 0.0, 0.05, -0.1});
  const Wrench load(0.45, -7.2, 0.0);
  const ModesResult r = find_modes(man, u, load, ModesOptions{});
  ASSERT_GE(r.num_stable(), 1) << r.message;
  EXPECT_TRUE(std::none_of(r.found_by.begin(), r.found_by.end(), [](const std::string& s) {
    return s.rfind("continuation", 0) == 0;
  })) << "a continuation reached the load: this test no longer tests the cold starts";
  EXPECT_TRUE(std::any_of(r.found_by.begin(), r.found_by.end(), [](const std::string& s) {
    return s.rfind("the beam-theory shapes at the straight pose", 0) == 0;
  })) << "no equilibrium from an undeflated cold start";
  const ForwardResult f = solve_forward(man, u, load, ForwardSolveOptions{});
  ASSERT_TRUE(f.report.converged()) << f.report.message;
  // The first (stable) mode, by the list's own duplicate rule.
  EXPECT_TRUE(same_equilibrium(man->model, f.state, r.modes[0].state, ModesOptions{}.duplicate_tolerance))
      << f.shape->pose.transpose();
}

// Under 7.6 N here every continuation stalls at a fold on the way and no
// cold start converges: the search had no root to start from and listed
// nothing, while solve_forward's fallback descends the energy from where
// its paths stalled to a stable state (the platform turned over, 2.1 rad).
// The same descents now begin the search.
TEST(Modes, DescendsFromWhereEveryContinuationStalled) {
  const auto man = default_manipulator();
  const Inputs u = make_inputs({-0.031, -0.058, 0.001, -0.019, 0.030, 0.014});
  const Wrench load(-0.36, -7.55, 0.0);
  const ModesResult r = find_modes(man, u, load, ModesOptions{});
  ASSERT_GE(r.num_stable(), 1) << r.message;
  EXPECT_EQ(r.found_by[0].rfind("energy descent from where the continuation", 0), 0u) << r.found_by[0];
  EXPECT_GT(std::abs(r.modes[0].shape->pose(2)), 2.0);  // turned over
  const ForwardResult f = solve_forward(man, u, load, ForwardSolveOptions{});
  ASSERT_TRUE(f.report.converged()) << f.report.message;
  EXPECT_TRUE(same_equilibrium(man->model, f.state, r.modes[0].state, ModesOptions{}.duplicate_tolerance))
      << f.shape->pose.transpose();
}

TEST(Modes, LimitsAndOptions) {
  const auto man = default_manipulator();
  ModesOptions o;
  o.max_starts = 3;
  ModesResult r = find_modes(man, kMirrorInputs, Wrench::Zero(), o);
  EXPECT_EQ(r.starts_tried, 3);
  EXPECT_NE(r.message.find("limit of 3 starts"), std::string::npos) << r.message;

  o = ModesOptions{};
  o.time_limit_s = 1e-9;
  r = find_modes(man, kMirrorInputs, Wrench::Zero(), o);
  EXPECT_TRUE(r.time_limit_reached);
  EXPECT_FALSE(r.found());
  // No solve began: the status is the limit's, and no empty "last solve".
  EXPECT_EQ(r.status, SolveStatus::kTimeLimit);
  EXPECT_NE(r.message.find("time limit"), std::string::npos) << r.message;
  EXPECT_EQ(r.message.find("last solve"), std::string::npos) << r.message;

  // The limit also stops a start under way: at n = 2000 the first
  // continuation took about 12 ms on the development machine (more in the
  // sanitized build), an order above the 1 ms limit, so nothing is found.
  // Before the limit was every solve's deadline, that continuation ran on
  // and found the equilibrium. (Should the set-up before the first start
  // take the whole 1 ms on a loaded machine, the outcome is the same.)
  {
    Model fine = default_model();
    fine.discretization.segments = 2000;
    o = ModesOptions{};
    o.time_limit_s = 1e-3;
    r = find_modes(fine, kMirrorInputs, Wrench::Zero(), o);
    EXPECT_TRUE(r.time_limit_reached);
    EXPECT_FALSE(r.found()) << r.message;
    EXPECT_EQ(r.status, SolveStatus::kTimeLimit) << r.message;
  }

  const auto refused = [&](ModesOptions bad) {
    std::string why;
    EXPECT_FALSE(bad.validate(&why));
    EXPECT_FALSE(why.empty());
    EXPECT_THROW(find_modes(man, kMirrorInputs, Wrench::Zero(), bad), std::invalid_argument);
  };
  o = ModesOptions{};
  o.max_starts = 0;
  refused(o);
  o = ModesOptions{};
  o.duplicate_tolerance = 0;
  refused(o);
  o = ModesOptions{};
  o.bow_angle = -1;
  refused(o);
  o = ModesOptions{};
  o.guess_poses = {Pose(0, NAN, 0)};
  refused(o);
  o = ModesOptions{};
  o.solver = "no-such-solver";
  EXPECT_THROW(find_modes(man, kMirrorInputs, Wrench::Zero(), o), std::invalid_argument);
  o = ModesOptions{};
  o.guess_states = {Eigen::VectorXd::Zero(5)};
  EXPECT_THROW(find_modes(man, kMirrorInputs, Wrench::Zero(), o), std::invalid_argument);
  EXPECT_THROW(find_modes(man, kMirrorInputs, Wrench(NAN, 0, 0), ModesOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace ppcm
