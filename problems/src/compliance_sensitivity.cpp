#include "ppcm/problems/compliance_sensitivity.hpp"

#include <cmath>

#include <array>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "ppcm/problems/chain_hessian.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"

namespace ppcm {

namespace {

// M is taken as singular below this reciprocal condition number (LU 1-norm
// estimate, after equilibration): C would then carry fewer than ~4 correct
// digits (relative error ~ eps / rcond), its derivative fewer still.
// Measured on the default model: bent, loaded equilibria 1e-5 (n = 20 and
// 80, axial joints on or off); the straight home configuration 1e-36 (A
// loses rank: a self-stress of the parallel strips), or 1e-8 with axial
// joints (the strips stretch, M is regular and C smooth there).
constexpr double kMinReciprocalCondition = 1e-12;
constexpr int kLargestDenseFallback = 300;  // segments: a dense LU of ~900 unknowns, ~0.1 s (no axial joints)

// Symmetric Ruiz equilibration: D with every row of D M D of largest entry
// near 1, so that rcond measures M and not the units of its rows (N m/rad,
// N/m, m). Powers of two keep the scaling exact. r: scratch.
void equilibrate(const Eigen::MatrixXd& M, Eigen::VectorXd& D, Eigen::VectorXd& r) {
  constexpr int kMaxSweeps = 10;  // two suffice for the default model
  const int N = static_cast<int>(M.rows());
  D.setOnes(N);
  r.resize(N);
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    for (int i = 0; i < N; ++i) r(i) = M.col(i).cwiseAbs().cwiseProduct(D).maxCoeff() * D(i);
    bool done = true;
    for (int i = 0; i < N; ++i) {
      if (!(r(i) > 0)) continue;  // a zero row: singular, rcond says so
      D(i) /= std::sqrt(r(i));
      done = done && std::abs(r(i) - 1.0) < 0.5;
    }
    if (done) break;
  }
  for (int i = 0; i < N; ++i) D(i) = std::exp2(std::round(std::log2(D(i))));
}

// As in the structured equilibrium analysis: a limb whose closure Jacobian
// nearly loses rank (structured_rank below 3, chain_hessian.hpp), or an
// eigenvalue of M_j or S below 1e-10 of the largest, leaves the decision to
// the dense path.
constexpr double kStructuredRegularity = 1e-10;

// W = M^-1 [B; 0] in blocks: the pose rows (C before symmetrising), and
// per limb the multiplier rows and the passive-joint rows.
struct KktColumns {
  Eigen::Matrix3d pose;
  std::array<Eigen::Matrix3d, kNumLimbs> lambda;
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 3>, kNumLimbs> theta;  // np x 3
};

// Per-thread workspace, reused between calls: at n = 80, zeroing the fresh
// pages of a new N x N matrix (0.5 MB) cost as much as its LU (measured).
struct Workspace {
  EnergyData d;  // without its m x m scratch unless the dense path runs
  KktColumns w;
  std::array<SemiseparableMatrix, kNumLimbs> H;
  std::array<SemiseparableLdlt, kNumLimbs> ldlt;
  std::array<Eigen::Matrix3d, kNumLimbs> Minv_A_pose;  // M_j^-1 A_pj
  Eigen::MatrixXd M;  // the dense KKT matrix, equilibrated and factorised in place
  Eigen::VectorXd D, r;
  Eigen::MatrixXd rhs, W;  // D [B; 0], M^-1 [B; 0]
  Eigen::VectorXd shells, g_hessian, g_jacobian;
  Eigen::Matrix<double, 2, Eigen::Dynamic> Q;  // tip-point rows of the multiplier-joint blocks
  Eigen::VectorXd x, g;                        // energy-form variables; one gradient
};

Workspace& workspace() {
  thread_local Workspace ws;
  return ws;
}

// The structured block elimination (see the header). False where it is not
// to be trusted; the dense path then decides.
bool solve_kkt_structured(const EnergyEquilibrium& energy, const Eigen::VectorXd& x,
                          const Eigen::Matrix<double, 9, 1>& lambda, Workspace& ws) {
  const int np = energy.layout().np;
  EnergyData& d = ws.d;
  Eigen::Matrix3d S = energy.hessian_pose_block(x, lambda);
  for (int j = 0; j < kNumLimbs; ++j) {
    if (Eigen::Matrix3d U; structured_rank(d.A_theta[j], &U) != 3) return false;
    limb_hessian_generators(d.kin[j], lambda.segment<2>(3 * j), energy.chain(j).passive_stiffness, 1.0, &ws.H[j]);
    ws.ldlt[j].resize(np, ws.H[j].rank());
    Eigen::Matrix3d M;  // X_j = H_j^-1 A_j^T goes into W_theta_j first
    if (!tip_held_solve(ws.H[j], d.A_theta[j], 0.0, &ws.ldlt[j], &ws.w.theta[j], &M)) return false;
    const Eigen::Vector3d me = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M, Eigen::EigenvaluesOnly).eigenvalues();
    if (!me.allFinite() || !(me.cwiseAbs().minCoeff() > kStructuredRegularity * me.cwiseAbs().maxCoeff())) return false;
    // M_j is symmetric but indefinite where the limb is unstable, and its
    // diagonal spans the axial and bending compliances: a pivoted LU
    // (backward stable; an eigen-decomposition inverse lost digits with
    // axial joints, an LDL^T with diagonal pivoting is not meant for
    // indefinite matrices).
    ws.Minv_A_pose[j] = Eigen::PartialPivLU<Eigen::Matrix3d>(M).solve(d.A_pose[j]);
    S += d.A_pose[j].transpose() * ws.Minv_A_pose[j];
  }
  S = 0.5 * (S + S.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(S);
  const Eigen::Vector3d ev = eig.eigenvalues();
  if (!ev.allFinite() || !(ev.cwiseAbs().minCoeff() > kStructuredRegularity * ev.cwiseAbs().maxCoeff())) return false;
  ws.w.pose = eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  for (int j = 0; j < kNumLimbs; ++j) {
    ws.w.lambda[j] = ws.Minv_A_pose[j] * ws.w.pose;
    ws.w.theta[j] = -ws.w.theta[j] * ws.w.lambda[j];  // -X_j W_lambda_j
  }
  return ws.w.pose.allFinite();
}

// The dense reference: LU of the equilibrated KKT matrix. Needs d's scratch.
bool solve_kkt_dense(const EnergyEquilibrium& energy, const Eigen::VectorXd& x,
                     const Eigen::Matrix<double, 9, 1>& lambda, Workspace& ws) {
  using Eigen::MatrixXd;
  const EnergyLayout& E = energy.layout();
  const int np = E.np, nx = E.size();
  const int N = nx + EnergyLayout::kNumConstraints;
  EnergyData& d = ws.d;
  energy.size_data(&d);  // now with the scratch

  // M = [[H, A^T], [A, 0]]; the limb and pose blocks of H straight into M.
  MatrixXd& M = ws.M;
  M.setZero(N, N);
  for (int j = 0; j < kNumLimbs; ++j) {
    energy.hessian_limb_block(j, lambda.segment<3>(3 * j), 1.0, d, M.block(E.theta(j), E.theta(j), np, np));
    const int row = nx + E.constraint_row(j);
    M.block(row, E.theta(j), 3, np) = d.A_theta[j];
    M.block<3, 3>(row, E.pose()) = d.A_pose[j];
    M.block(E.theta(j), row, np, 3) = d.A_theta[j].transpose();
    M.block<3, 3>(E.pose(), row) = d.A_pose[j].transpose();
  }
  M.block<3, 3>(E.pose(), E.pose()) = energy.hessian_pose_block(x, lambda);

  const Eigen::VectorXd& D = ws.D;
  equilibrate(M, ws.D, ws.r);
  M.array().colwise() *= D.array();
  M.array().rowwise() *= D.array().transpose();
  const Eigen::PartialPivLU<Eigen::Ref<MatrixXd>> lu(M);  // in place
  if (!(lu.rcond() >= kMinReciprocalCondition)) return false;

  ws.rhs.setZero(N, 3);
  ws.rhs.block<3, 3>(E.pose(), 0) = D.segment<3>(E.pose()).asDiagonal();
  MatrixXd& W = ws.W;
  W.noalias() = lu.solve(ws.rhs);
  W.array().colwise() *= D.array();
  if (!W.allFinite()) return false;
  ws.w.pose = W.middleRows<3>(E.pose());
  for (int j = 0; j < kNumLimbs; ++j) {
    ws.w.lambda[j] = W.middleRows<3>(nx + E.constraint_row(j));
    ws.w.theta[j] = W.middleRows(E.theta(j), np);
  }
  return true;
}

// d<G, C>/dy_k = -<P, dM/dy_k> with P = W G W^T. Only three parts of P
// meet a varying part of M: the joint block P_theta,theta of each limb
// (H_j = K_p - f_j . d^2 p_tip), the pose corner (H_phi,phi =
// -sum f_j . R a_j), and the multiplier-joint blocks of both triangles
// (A_j's tip-point rows), which sum to Q_j = W_lambda (G + G^T) W_theta^T.
// The inputs q_j translate the whole chain and change neither H nor A;
// psi_j is joint 1 of the chain, before every passive joint. The pose is
// fixed, and F_j's moment does not enter M (the tip angle is linear in theta).
void contract(const InverseEquilibrium& problem, const EnergyEquilibrium& energy,
              const Eigen::Matrix<double, 9, 1>& lambda, const Eigen::Matrix3d& G, Workspace& ws,
              Eigen::Ref<Eigen::VectorXd> gradient) {
  const InverseLayout& L = problem.layout();
  const int np = L.np;
  const int m = energy.chain(0).num_joints(), first = m - np;  // chain index of passive joint 0
  const KktColumns& w = ws.w;
  gradient.setZero();
  const Eigen::Matrix3d Gs = G + G.transpose();
  const double P_phiphi = (w.pose * G * w.pose.transpose())(2, 2);
  const Eigen::Matrix2d R = Eigen::Rotation2D<double>(problem.pose()(2)).toRotationMatrix();
  ws.shells.setZero(m);  // the actuated joints' rows of W are 0
  ws.Q.setZero(2, m);
  ws.g_hessian.resize(m);
  ws.g_jacobian.resize(m);
  for (int j = 0; j < kNumLimbs; ++j) {
    const LimbKinematics& kin = ws.d.kin[j];
    const auto& U = w.theta[j];  // P_theta,theta = U G U^T
    // shells(c) = omega_c u_c^T G u_c + s_c^T (G + G^T) u_c, s_c = sum_{i<c} omega_i u_i.
    Eigen::RowVector3d s = Eigen::RowVector3d::Zero();
    for (int i = 0; i < np; ++i) {
      const double omega = kin.spatial_jacobian(2, first + i);
      const Eigen::RowVector3d u = U.row(i);
      ws.shells(first + i) = omega * u.dot(u * G.transpose()) + s.dot(u * Gs.transpose());
      s += omega * u;
    }
    ws.Q.rightCols(np).noalias() = (w.lambda[j].topRows<2>() * Gs) * U.transpose();
    const se2::Vec2 f = lambda.segment<2>(3 * j);
    // Joints (psi and theta): dH_j = -d(f . d^2 p_tip), dA_j = d(d p_tip).
    limb_tip_force_hessian_gradient_from_shells(kin, f, ws.shells, ws.g_hessian);
    limb_tip_point_jacobian_gradient(kin, ws.Q, ws.g_jacobian);
    gradient(2 * j + 1) = ws.g_hessian(1) - ws.g_jacobian(1);
    gradient.segment(L.theta(j), np) = ws.g_hessian.tail(np) - ws.g_jacobian.tail(np);
    // Tip force: H_j and the pose corner are linear in f.
    const se2::Vec2 Ra = R * problem.model().attachments[j];
    const se2::Vec2 tf = limb_tip_force_hessian_contraction(kin, ws.shells);
    for (int c = 0; c < 2; ++c) gradient(L.wrench(j) + c) = tf(c) + P_phiphi * Ra(c);
  }
}

// The energy form at y, its constraints evaluated, the multipliers, and W.
// False where M is singular (or y is not a valid point), and, for a
// derivative (`derivative`) beyond kLargestDenseFallback segments, where
// only the dense path could answer.
bool solve_at(const InverseEquilibrium& problem, const Eigen::VectorXd& y, AnalysisMethod method,
              const EnergyEquilibrium& energy, Eigen::Matrix<double, 9, 1>& lambda, Workspace& ws, bool derivative,
              bool* structured = nullptr) {
  Eigen::VectorXd& x = ws.x;
  const InverseLayout& L = problem.layout();
  const int np = L.np;
  x.resize(energy.layout().size());
  x.head(3 * np) = y.segment(L.theta(0), 3 * np);
  x.tail<3>() = problem.pose();
  energy.size_data(&ws.d, false);
  if (!energy.evaluate_constraints(x, nullptr, ws.d)) return false;
  for (int j = 0; j < kNumLimbs; ++j) {  // tip wrenches about the tip, from F_j
    const Eigen::Vector3d F = y.segment<3>(L.wrench(j));
    lambda.segment<3>(3 * j) << F(0), F(1), F(2) - se2::cross(ws.d.kin[j].tip.t, F.head<2>());
  }
  const bool fast = method == AnalysisMethod::kAutomatic && np > 3 && solve_kkt_structured(energy, x, lambda, ws);
  if (structured) *structured = fast;
  if (fast) return true;
  // Automatic, for a derivative: the dense fallback only up to
  // kLargestDenseFallback segments. Beyond, where the elimination refuses
  // (a nearly straight strip), a dense LU costs seconds per call (3000
  // unknowns at n = 1000), and the chart refinement asked for one at every
  // step near such a strip. A value (C alone) still takes it, as the
  // analysis does.
  if (method == AnalysisMethod::kAutomatic && derivative &&
      problem.model().discretization.segments > kLargestDenseFallback)
    return false;
  return solve_kkt_dense(energy, x, lambda, ws);
}

}  // namespace

bool compliance_sensitivity(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                            const ComplianceWeight& weight, Eigen::VectorXd* gradient, AnalysisMethod method) {
  const InverseLayout& L = problem.layout();
  if (y.size() != L.size() || !y.allFinite()) return false;
  const EnergyEquilibrium energy(problem.manipulator(), problem.inputs_of(y), problem.load());
  Workspace& ws = workspace();
  Eigen::Matrix<double, 9, 1> lambda;
  if (!solve_at(problem, y, method, energy, lambda, ws, gradient != nullptr)) return false;
  const Eigen::Matrix3d C_sym = 0.5 * (ws.w.pose + ws.w.pose.transpose());
  if (C) *C = C_sym;
  if (!gradient) return true;
  Eigen::Matrix3d G;
  if (!weight || !weight(C_sym, &G)) return false;
  gradient->resize(L.size());
  contract(problem, energy, lambda, G, ws, *gradient);
  return true;
}

bool compliance_sensitivity(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                            const Eigen::Matrix3d* G, Eigen::VectorXd* gradient, AnalysisMethod method) {
  if (!G || !gradient) return compliance_sensitivity(problem, y, C, ComplianceWeight(), nullptr, method);
  const ComplianceWeight fixed = [G](const Eigen::Matrix3d&, Eigen::Matrix3d* out) {
    *out = *G;
    return true;
  };
  return compliance_sensitivity(problem, y, C, fixed, gradient, method);
}

bool compliance_jacobian(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                         Eigen::MatrixXd* D, AnalysisMethod method, bool* structured) {
  const InverseLayout& L = problem.layout();
  if (y.size() != L.size() || !y.allFinite()) return false;
  const EnergyEquilibrium energy(problem.manipulator(), problem.inputs_of(y), problem.load());
  Workspace& ws = workspace();
  Eigen::Matrix<double, 9, 1> lambda;
  if (!solve_at(problem, y, method, energy, lambda, ws, D != nullptr, structured)) return false;
  if (C) *C = 0.5 * (ws.w.pose + ws.w.pose.transpose());
  if (!D) return true;
  // The six distinct entries with the symmetric unit weights (e_a e_b^T +
  // e_b e_a^T)/2, each copied to its mirror row.
  D->resize(9, L.size());
  Eigen::VectorXd& g = ws.g;
  g.resize(L.size());
  for (int a = 0; a < 3; ++a)
    for (int b = a; b < 3; ++b) {
      Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
      G(a, b) += 0.5;
      G(b, a) += 0.5;
      contract(problem, energy, lambda, G, ws, g);
      D->row(a + 3 * b) = g.transpose();
      D->row(b + 3 * a) = g.transpose();
    }
  return true;
}

}  // namespace ppcm
