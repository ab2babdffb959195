// Claims of the README's "Validation" section that no other test put to a
// test that could fail:
//   - the differential drive (docs/model.md §10) with radii other than the
//     default, in the library and through `ppcm inverse --model`;
//   - the Cartesian stiffness with axial compliance against finite
//     differences of whole solves, in every direction;
//   - "without K_J in the Jacobian the same test fails": Newton on the same
//     residual with K_J taken out of its Jacobian loses quadratic convergence.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "test_equilibria.hpp"
#include <nlohmann/json.hpp>

#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/problems/forward_residual.hpp"
#include "ppcm/solvers/dense_newton_system.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

// --- eq. 10 ---------------------------------------------------------------

// R = 20 mm, r = 7 mm: neither default (15, 10 mm), and R/r not 1.5, so
// swapped or defaulted radii give other numbers.
const DifferentialDrive kOtherDrive{0.020, 0.007};

// Eq. 10: psi = R/(2r) (phi1 - phi2), q = R/2 (phi1 + phi2).
void expect_eq10(const DifferentialDrive& d, double q, double psi, double phi1, double phi2, double tol) {
  EXPECT_NEAR(d.wheel_radius / (2 * d.passive_radius) * (phi1 - phi2), psi, tol);
  EXPECT_NEAR(d.wheel_radius / 2 * (phi1 + phi2), q, tol);
}

TEST(DifferentialDrive, MotorAnglesInvertEquation10WithOtherRadii) {
  // By hand: q = 0.03, psi = 0.2 give phi1,2 = (q +- r psi) / R = 1.57, 1.43.
  const auto by_hand = motor_angles(kOtherDrive, 0.03, 0.2);
  EXPECT_NEAR(by_hand[0], 1.57, 1e-14);  // round-off of O(1) values
  EXPECT_NEAR(by_hand[1], 1.43, 1e-14);
  int checked = 0;
  for (double q : {-0.2, -0.013, 0.0, 0.07})
    for (double psi : {-2.0, -0.3, 0.0, 0.45}) {
      const auto phi = motor_angles(kOtherDrive, q, psi);
      expect_eq10(kOtherDrive, q, psi, phi[0], phi[1], 1e-14);  // round-off of O(1) values
      ++checked;
    }
  EXPECT_EQ(checked, 16);
}

struct Outcome {
  int code = -1;
  std::string out;
};

Outcome run_ppcm(const std::string& args) {
  const std::string cmd = std::string(PPCM_BINARY) + " " + args + " 2>/dev/null";
  Outcome r;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(DifferentialDrive, TheToolUsesTheModelFilesRadii) {
  Model m = default_model();
  m.drive = kOtherDrive;
  const std::string path = "/tmp/ppcm_drive_" + std::to_string(getpid()) + ".json";
  std::ofstream(path) << model_to_json(m).dump(2);
  const Outcome r = run_ppcm("inverse --model " + path + " --pose 0.01,0.24,0.05 --segments 5 --solver newton --json");
  std::remove(path.c_str());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (int k = 0; k < kNumLimbs; ++k) {
    const double q = j["inputs"][2 * k].get<double>(), psi = j["inputs"][2 * k + 1].get<double>();
    const double phi1 = j["motor_angles"][k][0].get<double>(), phi2 = j["motor_angles"][k][1].get<double>();
    // JSON keeps 17 digits: round-off only.
    expect_eq10(kOtherDrive, q, psi, phi1, phi2, 1e-12);
  }
}

// --- stiffness with axial compliance ---------------------------------------

using test::make_inputs;

struct Loaded {
  Inputs u;
  Wrench load;
};
const std::vector<Loaded> kBent = {
    {make_inputs({-0.06, 0.3, 0.0, 0.1, 0.05, -0.2}), Wrench(1, -2, 0.05)},
    {make_inputs({-0.03, -0.2, 0.02, -0.4, 0.09, -0.3}), Wrench(-0.5, 1.0, -0.02)},
    // Nearly straight: the axial springs set the stiffest direction.
    {make_inputs({-0.04, 0.02, 0.0, 0.01, 0.04, -0.02}), Wrench(0.2, -1.0, 0.0)},
};

// The load (fx, fy, mz at the platform origin) that holds the platform at
// `pose`: the strips solved with their tips clamped there (held pose), the
// load is what balances their spatial tip wrenches.
Wrench holding_load(const ForwardEquilibrium& free, const Eigen::VectorXd& start, const Pose& pose) {
  ForwardEquilibrium held(free.manipulator(), free.inputs(), free.load());
  held.set_held_pose(pose);
  Eigen::VectorXd x = start;
  x.segment<3>(held.layout().pose()) = pose;
  // Tighter than the default 1e-10: a closure residual of 1e-10 m times the
  // axial stiffness EA/L ~ 4e6 N/m would leave 4e-4 N in the wrenches.
  ForwardBackendOptions tight = forward_backend("newton").defaults;
  tight.residual_tolerance = 1e-14;
  const SolveReport rep = make_forward_backend("newton", tight)->solve(held, &x);
  EXPECT_TRUE(rep.converged()) << rep.message;
  Eigen::Vector3d F = Eigen::Vector3d::Zero();
  for (int j = 0; j < kNumLimbs; ++j) F += x.segment<3>(held.layout().wrench(j));
  // spatial load = (fx, fy, x fy - y fx + mz)
  return {F(0), F(1), F(2) - pose(0) * F(1) + pose(1) * F(0)};
}

// Eigenvalues of K^-1/2 K_fd K^-1/2 (symmetrised): the ratio of the
// difference quotient's stiffness to K's in K's principal directions.
Eigen::Vector3d stiffness_ratios(const Eigen::Matrix3d& K, const Eigen::Matrix3d& K_fd) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(K);
  const Eigen::Matrix3d K_inv_sqrt = eig.operatorInverseSqrt();
  const Eigen::Matrix3d M = K_inv_sqrt * (0.5 * (K_fd + K_fd.transpose())) * K_inv_sqrt;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M).eigenvalues();
}

TEST(AxialStiffness, MatchesFiniteDifferencesOfHeldPoseSolvesInEveryDirection) {
  Model m = default_model();
  m.discretization = {20, true};
  const auto manipulator = make_manipulator(m);
  int checked = 0;
  for (const Loaded& c : kBent) {
    const ForwardResult r = solve_forward(manipulator, c.u, c.load, {});
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    ASSERT_TRUE(r.analysis.stiffness.has_value());
    const Eigen::Matrix3d K = *r.analysis.stiffness;
    const ForwardEquilibrium free(manipulator, c.u, c.load);
    const Pose pose = r.state.tail<3>();
    // Central differences in the pose, step 1e-8 (m, rad). Truncation is
    // ~h^2 |d^3 F| / K: nearly straight, the axial springs make it large
    // (measured 2e-2, 2e-4, 2e-6 at h = 1e-6, 1e-7, 1e-8). Round-off: the
    // solves' 1e-13 N over h K_min (~1e-7 N) ~ 1e-6.
    const double h = 1e-8;
    Eigen::Matrix3d K_fd;
    for (int k = 0; k < 3; ++k) {
      Pose plus = pose, minus = pose;
      plus(k) += h;
      minus(k) -= h;
      K_fd.col(k) = (holding_load(free, r.state, plus) - holding_load(free, r.state, minus)) / (2 * h);
    }
    // The load that holds the equilibrium's own pose is the load itself.
    EXPECT_LT((holding_load(free, r.state, pose) - c.load).lpNorm<Eigen::Infinity>(), 1e-9);
    const Eigen::Vector3d ratios = stiffness_ratios(K, K_fd);
    std::cout << "[axial stiffness] eig(K^-1/2 K_fd K^-1/2) - 1 = " << (ratios.array() - 1).transpose()
              << " (K's eigenvalues " << Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(K).eigenvalues().transpose()
              << ")\n";
    // Every direction within 1e-5 of its own stiffness (the error above,
    // measured 2e-8 bent and 1.5e-6 nearly straight).
    EXPECT_LT((ratios.array() - 1).abs().maxCoeff(), 1e-5);
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(kBent.size()));
}

// --- K_J ablation ---------------------------------------------------------

// The forward residual with its closed-form Jacobian, K_J added back to the
// joint blocks (the residual's joint block is K_p - K_J): the Jacobian that
// Newton would use without K_J. There is no such option in solvers/.
class ResidualWithoutKJ final : public Residual {
 public:
  explicit ResidualWithoutKJ(const ForwardEquilibrium& problem) : problem_(problem), data_(problem.make_data()) {}
  int num_unknowns() const override { return problem_.layout().size(); }
  int num_residuals() const override { return problem_.layout().size(); }
  bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* r, Eigen::MatrixXd* J) override {
    if (!problem_.evaluate(x, r, J, data_)) return false;
    if (!J) return true;
    const ForwardLayout& L = problem_.layout();
    Eigen::MatrixXd K_J(data_.K_J.rows(), data_.K_J.cols());
    for (int j = 0; j < kNumLimbs; ++j) {
      limb_wrench_jacobian(data_.kin[j], x.segment<3>(L.wrench(j)), K_J);
      J->block(L.joint_row(j), L.theta(j), L.np, L.np) += K_J.bottomRightCorner(L.np, L.np);
      joint_block_is_k_p_ =
          joint_block_is_k_p_ && J->block(L.joint_row(j), L.theta(j), L.np, L.np)
                                         .isApprox(Eigen::MatrixXd(problem_.chain(j).passive_stiffness.asDiagonal()), 1e-12);
    }
    return true;
  }
  // Every joint block left was exactly diag(K_p): only K_J was taken out.
  bool joint_block_is_k_p() const { return joint_block_is_k_p_; }

 private:
  const ForwardEquilibrium& problem_;
  ForwardData data_;
  bool joint_block_is_k_p_ = true;
};

// The quadratic-convergence test of test_newton.cpp (Newton.ConvergesQuadratically):
// wherever the residual is still well above round-off and the full step was
// taken, r_{k+1} <= 1e3 r_k^2. Returns the steps it applied to and the worst
// ratio r_{k+1} / r_k^2 among them.
struct QuadraticTest {
  int steps = 0;
  double worst_ratio = 0;
  bool passes() const { return steps >= 1 && worst_ratio < 1e3; }
};
QuadraticTest quadratic_test(const SolveReport& rep) {
  QuadraticTest t;
  for (size_t k = 1; k < rep.history.size(); ++k) {
    const double r0 = rep.history[k - 1].residual_inf, r1 = rep.history[k].residual_inf;
    if (r0 < 1e-2 && r1 > 1e-12 && rep.history[k].step_fraction == 1.0) {
      ++t.steps;
      t.worst_ratio = std::max(t.worst_ratio, r1 / (r0 * r0));
    }
  }
  return t;
}

std::string history(const SolveReport& rep) {
  std::string s;
  char buf[16];
  for (const auto& h : rep.history) {
    std::snprintf(buf, sizeof buf, " %.1e", h.residual_inf);
    s += buf;
  }
  return s;
}

TEST(KJAblation, NewtonWithoutKJLosesQuadraticConvergence) {
  const Model m = default_model();
  const Loaded& c = kBent[0];
  const ForwardResult solved = solve_forward(m, c.u, c.load, {});
  ASSERT_TRUE(solved.report.converged()) << solved.report.message;
  // The start of test_newton.cpp: a few percent away in every unknown.
  Eigen::VectorXd start = solved.state;
  for (int i = 0; i < start.size(); ++i) start(i) += 0.02 * (0.3 + std::abs(start(i))) * std::sin(1.7 * i + 0.4);

  const ForwardEquilibrium p(m, c.u, c.load);
  ForwardResidual exact(p);
  ResidualWithoutKJ ablated(p);
  DenseNewtonSystem with_kj(exact, 1e-12), without_kj(ablated, 1e-12);
  NewtonOptions options;
  options.max_iterations = 200;
  Eigen::VectorXd x_with = start, x_without = start;
  const SolveReport a = newton_solve(with_kj, options, &x_with);
  const SolveReport b = newton_solve(without_kj, options, &x_without);
  std::cout << "[K_J ablation] with K_J:" << history(a) << "\n[K_J ablation] without:" << history(b) << "\n";
  ASSERT_TRUE(ablated.joint_block_is_k_p());
  ASSERT_TRUE(a.converged()) << a.message;
  const QuadraticTest qa = quadratic_test(a), qb = quadratic_test(b);
  EXPECT_TRUE(qa.passes()) << qa.steps << " steps, worst ratio " << qa.worst_ratio;
  // Without K_J: the same test fails (the steps it applies to exist, and
  // r_{k+1} / r_k^2 exceeds its bound)...
  EXPECT_GE(qb.steps, 1);
  EXPECT_FALSE(qb.passes()) << qb.steps << " steps, worst ratio " << qb.worst_ratio;
  // ...because the iteration is linear: r_{k+1} / r_k settles at a rate
  // well away from 0 while the residual is above round-off.
  int linear_steps = 0;
  for (size_t k = 1; k < b.history.size(); ++k) {
    const double r0 = b.history[k - 1].residual_inf, r1 = b.history[k].residual_inf;
    if (r0 < 1e-3 && r1 > 1e-12) linear_steps += r1 / r0 > 1e-2;
  }
  EXPECT_GE(linear_steps, 3);
  EXPECT_GT(b.iterations, a.iterations);
}

}  // namespace
}  // namespace ppcm
