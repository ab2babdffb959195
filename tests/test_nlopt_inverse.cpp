#include <chrono>
#include <cstdio>
#include <sstream>
#include <cstdlib>
#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/inverse_solve.hpp"

namespace ppcm {
namespace {

TEST(Explore, Objectives) {
  Model m = default_model();
  if (const char* e = std::getenv("PPCM_N")) m.discretization.segments = std::atoi(e);
  const Inputs home = straight_configuration(m).inputs;
  const double l = characteristic_length(m);
  NearestObjective nearest(home, l);
  auto energy = make_min_energy_objective();
  for (const Pose& p : {Pose(0.01, 0.24, 0.05), Pose(-0.02, 0.235, -0.1), Pose(0.03, 0.22, 0.2)}) {
    if (std::getenv("PPCM_POSE1") && p(0) != 0.01) continue;
    for (const InverseObjective* obj : std::vector<const InverseObjective*>{&nearest, energy.get()}) {
      for (const char* solver : {"newton", "nlopt", "nlopt-global"}) {
        if (std::string(solver) == "newton" && obj != &nearest) continue;
        if (std::getenv("PPCM_GLOBAL_ONLY") && std::string(solver) != "nlopt-global") continue;
        InverseSolveOptions o;
        o.solver = solver;
        const InverseResult r = solve_inverse(m, p, Wrench::Zero(), *obj, o);
        std::printf("%s %s pose %g %g %g: %s f=%.15g it=%d t=%.4f  %s\n", obj->name().c_str(), solver, p(0), p(1), p(2),
                    to_string(r.report.status), r.objective_value, r.report.iterations, r.report.time_s,
                    r.report.message.c_str());
      }
    }
  }
}

TEST(Explore, Stiffness) {
  Model m = default_model();
  if (const char* e = std::getenv("PPCM_N")) m.discretization.segments = std::atoi(e);
  const double l = characteristic_length(m);
  for (const Inputs& u : {(Inputs() << -0.05, 0.1, 0.01, -0.05, 0.06, 0.08).finished(),
                          (Inputs() << -0.03, -0.2, 0.0, 0.1, 0.05, 0.3).finished()}) {
    const Wrench load(0.3, -0.5, 0.01);
    const ForwardResult f = solve_forward(m, u, load, {});
    ASSERT_TRUE(f.report.converged());
    ASSERT_TRUE(f.analysis.stiffness.has_value());
    const Eigen::Matrix3d K = *f.analysis.stiffness;
    const Pose p = f.state.tail<3>();
    auto target = make_target_stiffness_objective(K);
    auto maxs = make_max_stiffness_objective(Eigen::Vector3d(1, 0, 0), l);
    for (const InverseObjective* obj : std::vector<const InverseObjective*>{target.get(), maxs.get()}) {
      for (const char* solver : {"nlopt", "nlopt-global"}) {
        InverseSolveOptions o;
        o.solver = solver;
        const InverseResult r = solve_inverse(m, p, load, *obj, o);
        double err = -1;
        if (r.equilibrium.analysis.stiffness) err = (*r.equilibrium.analysis.stiffness - K).norm() / K.norm();
        std::printf("%s %s: %s f=%.6g relK=%.3g it=%d t=%.4f du=%.3g %s\n", obj->name().c_str(), solver,
                    to_string(r.report.status), r.objective_value, err, r.report.iterations, r.report.time_s,
                    (r.inputs - u).norm(), r.report.message.c_str());
      }
    }
  }
}

TEST(Explore, ManyTargets) {
  Model m = default_model();
  if (const char* e = std::getenv("PPCM_N")) m.discretization.segments = std::atoi(e);
  const Inputs home = straight_configuration(m).inputs;
  std::srand(std::getenv("PPCM_SRAND") ? std::atoi(std::getenv("PPCM_SRAND")) : 5);
  const char* solver = std::getenv("PPCM_SOLVER") ? std::getenv("PPCM_SOLVER") : "nlopt";
  int ok = 0, total = 0, evals = 0; double time = 0;
  for (int k = 0; k < (std::getenv("PPCM_COUNT") ? std::atoi(std::getenv("PPCM_COUNT")) : 12); ++k) {
    Inputs d;
    for (int i = 0; i < 6; ++i) d(i) = (std::rand() / double(RAND_MAX) * 2 - 1) * (i % 2 == 0 ? 0.03 : 0.3);
    const Inputs u = home + d;
    const Wrench load(0.2, -0.3, 0.0);
    const ForwardResult f = solve_forward(m, u, load, {});
    if (!f.report.converged() || !f.analysis.stiffness) continue;
    const Eigen::Matrix3d K = *f.analysis.stiffness;
    auto target = make_target_stiffness_objective(K);
    if (std::getenv("PPCM_ONLY") && std::atoi(std::getenv("PPCM_ONLY")) != k) continue;
    if (std::getenv("PPCM_SET_TRUE")) { std::ostringstream os; os << u.transpose(); setenv("PPCM_TRUE_U", os.str().c_str(), 1); }
    InverseSolveOptions o;
    o.solver = solver;
    const InverseResult r = solve_inverse(m, f.state.tail<3>(), load, *target, o);
    ++total; ok += r.report.converged(); evals += r.report.iterations; time += r.report.time_s;
    std::printf("target %d: %s f=%.3g it=%d t=%.3f %s\n", k, to_string(r.report.status), r.objective_value, r.report.iterations, r.report.time_s, r.report.message.substr(0, 160).c_str());
  }
  std::printf("%s: %d of %d converged, %d evaluations, %.3f s\n", solver, ok, total, evals, time);
}

}  // namespace
}  // namespace ppcm
