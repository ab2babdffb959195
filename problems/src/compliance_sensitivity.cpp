#include "ppcm/problems/compliance_sensitivity.hpp"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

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

// Per-thread workspace, reused between calls: at n = 80, zeroing the fresh
// pages of a new N x N matrix (0.5 MB) cost as much as its LU (measured).
struct Workspace {
  Eigen::MatrixXd M;  // the KKT matrix, equilibrated and factorised in place
  Eigen::VectorXd D, r;
  Eigen::MatrixXd rhs, W;                           // D [B; 0], M^-1 [B; 0]
  Eigen::MatrixXd P;                                // W_theta G W_theta^T, chain-sized
  Eigen::Matrix<double, 2, Eigen::Dynamic> Q;       // tip-point rows of the multiplier-joint blocks
  Eigen::VectorXd g_hessian, g_jacobian;
};

}  // namespace

bool compliance_sensitivity(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::Matrix3d* C,
                            const Eigen::Matrix3d* G, Eigen::VectorXd* gradient) {
  using Eigen::MatrixXd;
  const InverseLayout& L = problem.layout();
  if (y.size() != L.size() || !y.allFinite()) return false;
  const int np = L.np;

  // The energy form at the inputs of y, its variables x = (theta, pose).
  const EnergyEquilibrium energy(problem.model(), problem.inputs_of(y), problem.load());
  const EnergyLayout& E = energy.layout();
  const int nx = E.size();
  const int N = nx + EnergyLayout::kNumConstraints;
  Eigen::VectorXd x(nx);
  x.head(3 * np) = y.segment(L.theta(0), 3 * np);
  x.tail<3>() = problem.pose();
  EnergyData d = energy.make_data();
  if (!energy.evaluate_constraints(x, nullptr, d)) return false;
  Eigen::Matrix<double, 9, 1> lambda;  // tip wrenches about the tip, from F_j
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector3d F = y.segment<3>(L.wrench(j));
    lambda.segment<3>(3 * j) << F(0), F(1), F(2) - se2::cross(d.kin[j].tip.t, F.head<2>());
  }

  // M = [[H, A^T], [A, 0]]; the limb and pose blocks of H straight into M.
  thread_local Workspace ws;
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

  // W = M^-1 [B; 0] (N x 3); its pose rows are C.
  ws.rhs.setZero(N, 3);
  ws.rhs.block<3, 3>(E.pose(), 0) = D.segment<3>(E.pose()).asDiagonal();
  MatrixXd& W = ws.W;
  W.noalias() = lu.solve(ws.rhs);
  W.array().colwise() *= D.array();
  if (!W.allFinite()) return false;
  const Eigen::Matrix3d Cw = W.middleRows<3>(E.pose());
  if (C) *C = 0.5 * (Cw + Cw.transpose());
  if (!G || !gradient) return true;

  // d<G, C>/dy_k = -<P, dM/dy_k> with P = W G W^T. Only three parts of P
  // meet a varying part of M: the joint block P_theta,theta of each limb
  // (H_j = K_p - f_j . d^2 p_tip), the pose corner (H_phi,phi =
  // -sum f_j . R a_j), and the multiplier-joint blocks of both triangles
  // (A_j's tip-point rows), which sum to Q_j = W_lambda (G + G^T) W_theta^T.
  // The inputs q_j translate the whole chain and change neither H nor A;
  // psi_j is joint 1 of the chain, before every passive joint. The pose is
  // fixed, and F_j's moment does not enter M (the tip angle is linear in theta).
  gradient->setZero(L.size());
  const Eigen::Matrix3d Gs = *G + G->transpose();
  const double P_phiphi = (Cw * (*G) * Cw.transpose())(2, 2);
  const Eigen::Matrix2d R = Eigen::Rotation2D<double>(problem.pose()(2)).toRotationMatrix();
  const int m = energy.chain(0).num_joints();
  MatrixXd& P = ws.P;
  P.setZero(m, m);  // over the chain's joints; the actuated ones stay 0
  auto& Q = ws.Q;
  Q.setZero(2, m);
  Eigen::VectorXd& g_hessian = ws.g_hessian;
  Eigen::VectorXd& g_jacobian = ws.g_jacobian;
  g_hessian.resize(m);
  g_jacobian.resize(m);
  for (int j = 0; j < kNumLimbs; ++j) {
    const auto W_theta = W.middleRows(E.theta(j), np);
    const auto W_lambda = W.middleRows<3>(nx + E.constraint_row(j));
    P.bottomRightCorner(np, np).noalias() = W_theta * (*G) * W_theta.transpose();
    Q.rightCols(np).noalias() = (W_lambda * Gs * W_theta.transpose()).topRows<2>();
    const se2::Vec2 f = lambda.segment<2>(3 * j);
    // Joints (psi and theta): dH_j = -d(f . d^2 p_tip), dA_j = d(d p_tip).
    limb_tip_force_hessian_gradient(d.kin[j], f, P, g_hessian);
    limb_tip_point_jacobian_gradient(d.kin[j], Q, g_jacobian);
    (*gradient)(2 * j + 1) = g_hessian(1) - g_jacobian(1);
    gradient->segment(L.theta(j), np) = g_hessian.tail(np) - g_jacobian.tail(np);
    // Tip force: H_j and the pose corner are linear in f.
    const se2::Vec2 Ra = R * problem.model().attachments[j];
    for (int c = 0; c < 2; ++c) {
      limb_tip_force_hessian(d.kin[j], se2::Vec2::Unit(c), d.scratch);
      (*gradient)(L.wrench(j) + c) = P.cwiseProduct(d.scratch).sum() + P_phiphi * Ra(c);
    }
  }
  return true;
}

}  // namespace ppcm
