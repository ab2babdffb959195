// The Ipopt backends (forward and inverse); Ipopt's headers stay in the .cpp files.
#pragma once

#include <memory>
#include <string>

#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

// `ipopt`: least potential energy subject to closure (the energy form,
// EnergyEquilibrium), with the exact constraint Jacobian and Lagrangian
// Hessian in their block sparsity; the tip wrenches are the constraint
// multipliers. Being a minimiser, it tends to stable equilibria.
// Converged means Ipopt succeeded and the forward residual of the state it
// returns is below options.residual_tolerance, as for every backend. Where
// the closure is singular at the answer (parallel straight strips), the tip
// wrenches returned are the least-norm ones, and the message says so. The
// history holds Ipopt's KKT error per iteration (see the .cpp).
// Debian's Ipopt (MUMPS) is not thread-safe: the backend serialises its
// solves process-wide, so parallel callers wait for each other.
std::unique_ptr<ForwardBackend> make_ipopt_backend(const ForwardBackendOptions& options);

// How the forward Ipopt backend runs Ipopt. The default is `ipopt`: one
// application per backend object (options set once), a new TNLP and so a
// new NLP adapter, algorithm and MUMPS analysis for every solve; the start's
// tip wrenches as the closure multipliers (warm_start_init_point).
//
// warm_start: what an expert does for a sequence of nearby solves. One TNLP
// is kept by the backend object and re-bound to each new problem of the
// same size; Ipopt is told the structure is unchanged
// (warm_start_same_structure) and called through ReOptimizeTNLP, which keeps
// the NLP adapter, the algorithm objects and MUMPS' symbolic analysis. The
// start, primal and dual, is the incoming forward state: its joints and
// pose, and its tip wrenches as the closure multipliers (the energy form's
// multipliers, state_conversion). The energy form has no inequalities (no
// bounds either), so Ipopt's barrier parameter plays no part: mu_init and
// the warm_start_*_push options are left alone. Exact Hessian, print
// level 0, no output file, as the default. Answers are those of the default
// (same iterates from the same start, up to roundoff); only the set-up is
// saved. A size change builds a new TNLP (OptimizeTNLP).
//
// mumps_mem_percent: MUMPS' working space beyond its own estimate, in
// percent (0: Ipopt's default, 1000). At 1000 MUMPS allocates and touches
// eleven times its estimate at every factorisation, which is most of a
// solve's time at small n (measured at n = 20, warm: 2.4 ms at 1000, 1.5 ms
// at 10). Where MUMPS runs short, Ipopt doubles it and factorises again.
struct IpoptForwardConfig {
  bool warm_start = false;
  int mumps_mem_percent = 0;
  std::string name;  // the reported name; empty: "ipopt"
};

// What an Ipopt expert would choose for a sequence of nearby solves:
// warm_start and mumps_mem_percent 10, reported as "ipopt-warm" (in the
// registry under that name).
IpoptForwardConfig ipopt_warm_forward_config();

std::unique_ptr<ForwardBackend> make_ipopt_backend(const ForwardBackendOptions& options,
                                                   const IpoptForwardConfig& config);

// `ipopt` for the redundant inverse problem (InverseEquilibrium, docs/model.md §9):
// a thin translation of the shared InverseProgram into Ipopt's TNLP, every
// inverse unknown y = (u, theta, F) at once under Ipopt's interior point
// method, with
//  - the objective and its exact gradient (every InverseObjective),
//  - the forward residual at the pose as equality constraints, with the
//    exact Jacobian of InverseEquilibrium::evaluate handed over in its block
//    sparsity (InverseProgram::jacobian_structure(), which replaces the former
//    ipopt_inverse_jacobian_structure),
//  - the actuator limits as bounds on u, kept strictly (no bound relaxation),
//  - a limited-memory quasi-Newton (L-BFGS) Lagrangian Hessian: the exact
//    one would need the second derivatives of the constraint Jacobian, i.e.
//    third derivatives of the limb kinematics (and fourth ones for the
//    stiffness objectives, whose gradient already uses the third).
// Every evaluation goes through the program (its one-point caches, and its
// best feasible point, offered wherever the objective and the constraints
// are known at one point). It starts from the incoming y as is (ideally
// feasible: solve_inverse hands over a feasible point at the pose).
//
// Scaling (user scaling): Ipopt works on q in units of the mean strip length
// l, psi in rad, passive joints in 0.1 rad, forces in N and moments in N l
// (Ipopt's own magnitudes, not the program's variable_scale, which cost
// target-stiffness up to twice the iterations: see the .cpp); the constraint
// rows in the program's row_scale: closure in l (translation) and rad, joint
// rows in the torque of a strip bent to 1 rad over its length (EI/l),
// platform in N and N l; the objective is divided by its start gradient's
// max-norm in Ipopt's units, so that Ipopt's stationarity tolerance (1e-8) is
// relative (the objectives range over 1e-6..1).
//
// The end goes through finish_inverse_solve: kConverged exactly when Ipopt
// ends with Solve_Succeeded or Solved_To_Acceptable_Level AND its final y
// passes InverseProgram::judge (|r|_inf <= constraint_tolerance, u within
// the limits, projected-gradient stationarity relative 1e-5 in the program's
// scaled variables). Ipopt's success at a point the verdict refuses is
// kNoProgress; otherwise the status of the Ipopt return code
// (Maximum_Iterations_Exceeded -> kIterationLimit,
// Infeasible_Problem_Detected -> kInfeasible, ...), with a message naming
// the code and the failed test, and *y is the best feasible point within the
// limits among all the points Ipopt evaluated (lowest objective; the start
// if it is one), else Ipopt's last point, else the start.
//
// stop_when_feasible: a feasible start within the limits is returned at
// once (converged, 0 iterations); otherwise Ipopt stops after the first
// iteration by which the program has met one, and that best feasible point
// is returned as converged.
// iterations = Ipopt's iterations; history: one record per iteration, with
// the iterate's |r|_inf (Ipopt's unscaled constraint violation), the
// accepted step's max-norm in Ipopt's scaled unknowns and its line-search
// fraction.
//
// Debian's Ipopt (MUMPS) is not thread-safe: all Ipopt solves of the
// process (forward and inverse backends) run one at a time.
std::unique_ptr<InverseBackend> make_ipopt_inverse_backend(const InverseBackendOptions& options);

}  // namespace ppcm
