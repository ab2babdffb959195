// Multistart over the 3-dimensional redundancy of the inverse problem, with
// any local inverse backend (`nlopt-global` is this strategy over `nlopt`).
// The objectives with several local optima (the stiffness ones above all: a
// target stiffness has dozens of local minima at one pose, basins ~0.2 wide
// in the metric of `nearest`) need it.
//
// The local backend runs from the incoming y; then from seeds: feasible
// points reached by the `newton` inverse backend walking along
// the solution set from the incoming point towards deterministic (Halton)
// samples of the inputs across the limits. The seeds that are stable and
// within the limits, by increasing objective, are each polished by the local
// backend unless a better seed lies within cluster_radius (MLSL's rule); the
// best converged, stable optimum wins.
//
// Why sampled walks and not a library's own global method: the feasible set
// is a 3-dimensional manifold in 3n + 15 unknowns; MLSL accepts only bounds,
// and penalty-based evolutionary methods cannot stay on 3n + 12 nonlinear
// equalities. Walking onto the manifold with the problem's own Gauss-Newton
// keeps every start feasible.
#pragma once

#include <memory>

#include "ppcm/solvers/inverse_backend.hpp"

namespace ppcm {

// Defaults: on 24 attainable target stiffnesses (K of random stable loaded
// equilibria, default model, n = 20, cold start through solve_inverse) 22
// are found over `nlopt` (K to 1e-12; the other two end at 2 % and 3 %), in
// 0.85..2.7 s each; `nlopt` alone finds 3 (10..93 ms).
struct MultistartOptions {
  // Sampled inputs; each costs one Gauss-Newton walk (~3 ms at n = 20).
  int samples = 200;
  // Gauss-Newton iterations of a walk: a seed need not be the point
  // nearest to its sample (30 against 500: seeds as good, 3x faster).
  int walk_iterations = 30;
  // A seed is not polished when a better seed lies within this distance
  // (metric of `nearest`: q in l, psi in rad); measured basins are ~0.2.
  double cluster_radius = 0.15;
  // At most this many local runs from seeds (~5..50 ms each at n = 20).
  int max_local_runs = 200;
  // Offset into the Halton sequence: another seed, another deterministic
  // set of samples.
  unsigned seed = 0;

  // False, with a reason naming the option, when they cannot be used.
  bool validate(std::string* why) const;
};

// `name` is what the backend reports; `local` polishes, `walker` (the
// `newton` inverse backend, set to walk_iterations) seeds.
std::unique_ptr<InverseBackend> make_multistart_backend(std::string name, std::unique_ptr<InverseBackend> local,
                                                        std::unique_ptr<InverseBackend> walker,
                                                        const InverseBackendOptions& options,
                                                        const MultistartOptions& multistart = {});

}  // namespace ppcm
