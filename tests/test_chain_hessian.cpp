// The structured LDL^T of a limb's Hessian (chain_hessian.hpp) against
// Eigen's dense factorisations, its generators against
// EnergyEquilibrium::hessian_limb_block, and the structured analysis against
// the dense one at arbitrary bent points of the energy form (the analysis'
// formulas hold at any (x, lambda), not only at equilibria; equilibria are
// in test_analysis_structured.cpp, which needs the solvers).
#include <array>
#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/chain_hessian.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "energy_points.hpp"

namespace ppcm {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

SemiseparableMatrix random_matrix(int n, int r, double diagonal_shift, std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  SemiseparableMatrix H;
  H.resize(n, r);
  for (int i = 0; i < n; ++i) {
    H.diagonal(i) = diagonal_shift + N(rng);
    for (int c = 0; c < r; ++c) {
      H.lower_u(c, i) = N(rng) / std::sqrt(double(n));
      H.lower_w(c, i) = N(rng);
    }
  }
  return H;
}

int negative_eigenvalues(const MatrixXd& H) {
  const VectorXd ev = Eigen::SelfAdjointEigenSolver<MatrixXd>(H, Eigen::EigenvaluesOnly).eigenvalues();
  return static_cast<int>((ev.array() < 0).count());
}

TEST(ChainHessian, LdltMatchesTheDenseFactorisationOnRandomGenerators) {
  std::mt19937 rng(7);
  int indefinite = 0;
  for (int r : {1, 2, 3}) {
    for (int n : {1, 2, 5, 17, 60}) {
      for (double shift : {4.0, 0.5, -0.3}) {
        const SemiseparableMatrix H = random_matrix(n, r, shift, rng);
        const MatrixXd Hd = H.dense();
        SemiseparableLdlt f;
        f.resize(n, r);
        if (!f.factorize(H)) continue;  // a round-off pivot: refused, as documented
        // Inertia: Sylvester's law (exact counts; the matrices are far from singular
        // at these sizes unless a pivot was refused).
        EXPECT_EQ(f.negative_pivots(), negative_eigenvalues(Hd)) << "n " << n << " r " << r;
        indefinite += f.negative_pivots() > 0;
        // Solves to 1e-10 relative: the condition numbers here are < 1e4, so
        // a backward-stable solve leaves ~1e-12.
        const VectorXd b = VectorXd::Random(n);
        VectorXd x = b;
        f.solve_in_place(x);
        const VectorXd xd = Hd.ldlt().solve(b);
        const double cond = Eigen::JacobiSVD<MatrixXd>(Hd).singularValues()(0) /
                            Eigen::JacobiSVD<MatrixXd>(Hd).singularValues()(n - 1);
        if (cond < 1e4) EXPECT_LE((x - xd).norm(), 1e-10 * xd.norm()) << "n " << n << " r " << r;
        EXPECT_LE((Hd * x - b).norm(), 1e-10 * (Hd.norm() * x.norm() + b.norm()));
        // The product and the norm.
        VectorXd y(n);
        H.multiply(b, y, 0.25);
        EXPECT_LE((y - (Hd * b - 0.25 * b)).norm(), 1e-12 * (Hd.norm() + 1) * b.norm());
        EXPECT_NEAR(H.frobenius_norm(), Hd.norm(), 1e-12 * Hd.norm());
        // A shift: the count of eigenvalues below it.
        if (f.factorize(H, 0.7)) {
          EXPECT_EQ(f.negative_pivots(), negative_eigenvalues(Hd - 0.7 * MatrixXd::Identity(n, n)));
        }
      }
    }
  }
  EXPECT_GT(indefinite, 5);
}

TEST(ChainHessian, RefusesARoundOffPivot) {
  SemiseparableMatrix H;
  H.resize(3, 1);
  H.diagonal << 1.0, 1.0, 2.0;
  H.lower_u << 0.0, 1.0, 0.5;
  H.lower_w << 1.0, 0.0, 0.0;  // H(1,0) = 1: the second pivot is 1 - 1 = 0
  SemiseparableLdlt f;
  f.resize(3, 1);
  EXPECT_FALSE(f.factorize(H));
  EXPECT_TRUE(f.factorize(H, 0.5));
}

TEST(ChainHessian, GeneratorsGiveTheLimbBlock) {
  for (bool axial : {false, true}) {
    Model m = default_model();
    m.discretization = {12, axial};
    const EnergyEquilibrium e(m, Inputs::Zero(), Wrench::Zero());
    const BentPoint b = bent_point(e, 0.3, 3.0, 1);
    EnergyData d = e.make_data();
    e.evaluate_constraints(b.x, nullptr, d);
    const int np = e.layout().np;
    MatrixXd H(np, np);
    for (int j = 0; j < kNumLimbs; ++j) {
      e.hessian_limb_block(j, b.lambda.segment<3>(3 * j), 0.7, d, H);
      SemiseparableMatrix S;
      limb_hessian_generators(d.kin[j], b.lambda.segment<2>(3 * j), e.chain(j).passive_stiffness, 0.7, &S);
      EXPECT_LE((S.dense() - H).cwiseAbs().maxCoeff(), 1e-12 * H.cwiseAbs().maxCoeff());
    }
  }
}

// The platform Schur complement S = Hww + sum_j A_pose^T (A H^-1 A^T)^-1 A_pose
// in long double with dense LU: a reference for both methods.
Eigen::Matrix3d schur_in_long_double(const EnergyEquilibrium& e, const BentPoint& b) {
  using ML = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  EnergyData d = e.make_data();
  e.evaluate_constraints(b.x, nullptr, d);
  const int np = e.layout().np;
  ML S = e.hessian_pose_block(b.x, b.lambda).cast<long double>();
  MatrixXd H(np, np);
  for (int j = 0; j < kNumLimbs; ++j) {
    e.hessian_limb_block(j, b.lambda.segment<3>(3 * j), 1.0, d, H);
    const ML A = d.A_theta[j].cast<long double>(), Ap = d.A_pose[j].cast<long double>();
    const ML M = A * H.cast<long double>().fullPivLu().solve(A.transpose());
    S += Ap.transpose() * M.fullPivLu().solve(Ap);
  }
  return S.cast<double>();
}

// Structured against dense: compliance and stiffness to 1e-8 relative
// inextensible (both solve the same well-posed S; cond(H_j) ~ 1e3, measured
// ~1e-12), 1e-6 with axial springs: there the dense Y/Z elimination cancels
// terms of EA/l ~ 1e8 against EI/l ~ 1 (cond(H_j) ~ 1e8) and is itself off
// by up to 2e-8 from a long-double reference, while the structured S is
// within 1e-13 of it (checked below at 1e-10). The margin to 1e-9 of
// |margin| + 1e-12 k sqrt(n) (~||H||_F): the structured margin is certified
// to 1e-10 |margin| + 1e-14 ||H_j||_F, the dense eigenvalues carry a few
// eps ||H|| (||H|| ~ EA/l ~ 1e8 with axial springs).
void expect_same_analysis(const EquilibriumAnalysis& s, const EquilibriumAnalysis& dn, double scale,
                          double tolerance) {
  EXPECT_EQ(s.stable, dn.stable);
  EXPECT_EQ(s.platform_freedom, dn.platform_freedom);
  EXPECT_EQ(s.wrenches_unique, dn.wrenches_unique);
  EXPECT_NEAR(s.stability_margin, dn.stability_margin, 1e-12 * scale + 1e-8 * std::abs(dn.stability_margin));
  const double cn = dn.compliance.norm();
  EXPECT_LE((s.compliance - dn.compliance).norm(), tolerance * cn);
  ASSERT_EQ(s.stiffness.has_value(), dn.stiffness.has_value());
  if (s.stiffness) EXPECT_LE((*s.stiffness - *dn.stiffness).norm(), tolerance * dn.stiffness->norm());
}

TEST(ChainHessian, StructuredAnalysisEqualsTheDenseOneAtBentPoints) {
  int structured = 0, total = 0, unstable = 0;
  for (bool axial : {false, true}) {
    for (int n : {10, 20, 40}) {
      Model m = default_model();
      m.discretization = {n, axial};
      const EnergyEquilibrium e(m, Inputs::Zero(), Wrench::Zero());
      for (int seed = 0; seed < 4; ++seed) {
        for (double force : {0.5, 3.0, 20.0}) {
          SCOPED_TRACE("axial " + std::to_string(axial) + " n " + std::to_string(n) + " seed " +
                       std::to_string(seed) + " force " + std::to_string(force));
          const BentPoint b = bent_point(e, 0.4, force, seed);
          const EquilibriumAnalysis s = analyze_equilibrium(e, b.x, b.lambda);
          const EquilibriumAnalysis dn = analyze_equilibrium(e, b.x, b.lambda, AnalysisMethod::kDense);
          EXPECT_FALSE(dn.structured);
          const double scale = e.chain(0).passive_stiffness.maxCoeff() * std::sqrt(double(n));
          expect_same_analysis(s, dn, scale, axial ? 1e-6 : 1e-8);
          if (s.stiffness) {
            const Eigen::Matrix3d S = schur_in_long_double(e, b);
            EXPECT_LE((*s.stiffness - S).norm(), 1e-10 * S.norm());
          }
          ++total;
          structured += s.structured;
          unstable += !dn.stable;
        }
      }
    }
  }
  std::cout << "[chain_hessian] bent points: " << structured << " of " << total << " structured, " << unstable
            << " unstable\n";
  EXPECT_GE(structured, total - 2);  // the fallback is rare on bent strips
  EXPECT_GT(unstable, 3);
}

// Straight inextensible strips: no joint moves a tip along its strip, so
// that limb's closure has rank 2 and forbids the platform a direction.
// The structured analysis takes the rank-2 rows and the dense reference's
// admissible platform motions. Every choice of straight limbs (the others
// bent), at the home inputs (parallel strips) and with the bases turned
// (psi: strips at different angles), with the tip wrenches zero and
// arbitrary (tension or compression along the strips: the formulas hold at
// any lambda), so that the platform keeps 2, 1 or no freedom.
TEST(ChainHessian, StraightStripsTakeTheStructuredAnalysisAsTheDenseOne) {
  int unstable = 0;
  std::array<int, 4> freedoms{};  // cases per platform freedom
  for (int n : {10, 40}) {
    Model m = default_model();
    m.discretization = {n, false};
    const StraightConfiguration home = straight_configuration(m);
    std::mt19937 rng(7);
    std::normal_distribution<double> N(0.0, 1.0);
    for (bool turned : {false, true}) {
      Inputs u = home.inputs;
      if (turned) u(1) += 0.3, u(3) -= 0.2, u(5) += 0.5;
      const EnergyEquilibrium e(m, u, Wrench::Zero());
      const int np = e.layout().np;
      for (int straight = 1; straight < 8; ++straight) {  // bit j: limb j straight
        for (double force : {0.0, 3.0, 100.0}) {
          SCOPED_TRACE("n " + std::to_string(n) + " turned " + std::to_string(turned) + " straight limbs " +
                       std::to_string(straight) + " force " + std::to_string(force));
          VectorXd x = VectorXd::Zero(e.layout().size());
          x.tail<3>() = home.pose;
          for (int j = 0; j < kNumLimbs; ++j)
            if (!(straight >> j & 1))  // bent by 0.4 rad in all, as a sine along the strip
              for (int i = 0; i < np; ++i) x(j * np + i) = 0.4 / np * std::sin(3.0 * (i + 0.5) / np + j);
          // Forces of about `force` N (beyond the strips' buckling loads at
          // the largest), moments of a tenth of that in N m.
          Eigen::Matrix<double, 9, 1> lambda;
          for (int i = 0; i < 9; ++i) lambda(i) = force * N(rng) * (i % 3 == 2 ? 0.1 : 1.0);
          const EquilibriumAnalysis s = analyze_equilibrium(e, x, lambda);
          const EquilibriumAnalysis dn = analyze_equilibrium(e, x, lambda, AnalysisMethod::kDense);
          EXPECT_TRUE(s.structured);
          ASSERT_LT(dn.platform_freedom, 3);  // the case this test is about
          const double scale = e.chain(0).passive_stiffness.maxCoeff() * std::sqrt(double(n));
          expect_same_analysis(s, dn, scale, 1e-8);
          EXPECT_EQ(s.has_compliance, dn.has_compliance);
          ++freedoms[dn.platform_freedom];
          unstable += !dn.stable;
        }
      }
    }
  }
  EXPECT_GT(freedoms[0], 0);  // all three straight and turned: the platform is held rigidly
  EXPECT_GT(freedoms[1], 0);
  EXPECT_GT(freedoms[2], 0);
  EXPECT_GT(unstable, 0);  // compressed straight strips buckle: the unstable side is covered
}

}  // namespace
}  // namespace ppcm
