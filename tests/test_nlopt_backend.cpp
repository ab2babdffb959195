#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

Inputs inputs_of(double a, double b, double c, double d, double e, double f) {
  Inputs u;
  u << a, b, c, d, e, f;
  return u;
}

TEST(NloptProbe, Probe) {
  const int n = std::getenv("N") ? std::atoi(std::getenv("N")) : 20;
  const bool axial = std::getenv("AXIAL") != nullptr;
  Model model = default_model();
  model.discretization.segments = n;
  model.discretization.axial_compliance = axial;
  const Inputs u = inputs_of(-0.06, 0.3, 0, 0.1, 0.05, -0.2);
  const Wrench load(1, -2, 0.05);
  ForwardSolveOptions fo;
  fo.solver = "newton-dense";
  ForwardResult ref = solve_forward(model, u, load, fo);
  ASSERT_TRUE(ref.report.converged()) << ref.report.message;
  ForwardEquilibrium problem(model, u, load);
  const ForwardLayout& L = problem.layout();
  const Pose pose = ref.state.segment<3>(L.pose());
  std::printf("pose %g %g %g\n", pose(0), pose(1), pose(2));
  std::vector<std::pair<std::string, Eigen::VectorXd>> starts;
  Eigen::VectorXd pert = ref.state;
  for (int i = 0; i < 3 * L.np; ++i) pert(i) += 0.01 * std::sin(0.7 * i) * (axial && i % 2 ? 1e-6 : 1.0);
  pert.segment<3>(L.pose()) += Pose(0.002, -0.002, 0.01);
  starts.push_back({"perturbed", pert});
  starts.push_back({"guess", guess_state(problem, pose + Pose(0.005, 0.005, 0.05))});
  for (const char* name : {"newton-dense", "nlopt", "nlopt-auglag"}) {
    ForwardBackendOptions bo;
    if (std::getenv("TOL")) bo.residual_tolerance = std::atof(std::getenv("TOL"));
    if (std::getenv("MAXIT")) bo.max_iterations = std::atoi(std::getenv("MAXIT"));
    auto backend = make_forward_backend(name, bo);
    for (auto& [label, x0] : starts) {
      Eigen::VectorXd x = x0;
      SolveReport rep = backend->solve(problem, &x);
      double best = 1e300;
      for (auto& h : rep.history) best = std::min(best, h.residual_inf);
      std::printf("%-13s %-9s %-18s it=%5d t=%8.4f s |r|=%9.2e best=%9.2e dpose=%9.2e dF=%9.2e  %s\n", name,
                  label.c_str(), to_string(rep.status), rep.iterations, rep.time_s, rep.residual_inf, best,
                  (x - ref.state).segment<3>(L.pose()).lpNorm<Eigen::Infinity>(),
                  (x - ref.state).segment<9>(L.wrench(0)).lpNorm<Eigen::Infinity>(), rep.message.c_str());
      if (std::getenv("HIST")) for (auto& h : rep.history) std::printf("   %d %.2e %.2e %d\n", h.iteration, h.residual_inf, h.step_inf, h.minimum_norm);
    }
  }
}

}  // namespace
}  // namespace ppcm
