// No heap allocation inside a Newton iteration: every allocation of a
// forward solve happens when it is set up (workspaces sized once), so two
// solves of the same problem that take different numbers of iterations
// allocate exactly as often. Counted by replacing malloc and realloc in
// this test executable: Eigen takes its buffers from malloc directly (its
// aligned_malloc), the standard library through operator new, which calls
// malloc; glibc's own entry points do the allocating.
#include <atomic>
#include <cstdlib>

#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace {
std::atomic<long> allocations{0};
}  // namespace

// A sanitizer (CI's sanitized build: AddressSanitizer) has its own malloc
// and free: a block from glibc's would reach its free. There the counts are
// skipped; the Release build counts. (GCC defines __SANITIZE_*; Clang
// answers __has_feature.)
#if !defined(__has_feature)
#define PPCM_HAS_FEATURE(x) 0
#else
#define PPCM_HAS_FEATURE(x) __has_feature(x)
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || PPCM_HAS_FEATURE(address_sanitizer) || \
    PPCM_HAS_FEATURE(thread_sanitizer) || PPCM_HAS_FEATURE(memory_sanitizer)
constexpr bool kCountsAllocations = false;
#else
constexpr bool kCountsAllocations = true;
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t size) {
  ++allocations;
  return __libc_malloc(size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  ++allocations;
  return __libc_realloc(p, size);
}
#endif

namespace ppcm {
namespace {

TEST(Allocations, NoneInsideANewtonIteration) {
  if (!kCountsAllocations) GTEST_SKIP() << "a sanitizer replaces malloc";
  const Model m = default_model();
  const Inputs u = (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished();
  const Wrench load(1, -2, 0.05);
  const ForwardResult ref = solve_forward(m, u, load, {});
  ASSERT_TRUE(ref.report.converged());
  const ForwardEquilibrium problem(m, u, load);
  // Two starts at different distances: different iteration counts.
  auto start = [&](double scale) {
    Eigen::VectorXd x = ref.state;
    for (int i = 0; i < x.size(); ++i) x(i) += scale * (0.1 + std::abs(x(i))) * std::sin(2.3 * i + 1.0);
    return x;
  };
  // The structured backend only: the dense reference (newton-dense) takes
  // its n x n matrices as temporaries, as a reference may.
  {
    auto backend = make_forward_backend("newton");
    Eigen::VectorXd warm = start(1e-3);
    ASSERT_TRUE(backend->solve(problem, &warm).converged());  // sizes the backend's workspace
    long counts[2];
    int iterations[2];
    int k = 0;
    for (const double scale : {1e-4, 3e-2}) {
      Eigen::VectorXd x = start(scale);
      const long before = allocations.load();
      const SolveReport rep = backend->solve(problem, &x);
      counts[k] = allocations.load() - before;
      iterations[k] = rep.iterations;
      ASSERT_TRUE(rep.converged()) << rep.message;
      ++k;
    }
    ASSERT_NE(iterations[0], iterations[1]) << "the test needs two iteration counts";
    EXPECT_EQ(counts[0], counts[1]) << iterations[0] << " and " << iterations[1] << " iterations";
  }
}

// The structured backend keeps its workspace and the iteration's vectors
// across solves: once they fit, a solve allocates only its O(1)
// bookkeeping (the report's history and message), as often at n = 80 as at
// n = 10.
TEST(Allocations, ARepeatedSolveAllocatesAsOftenAtEveryN) {
  if (!kCountsAllocations) GTEST_SKIP() << "a sanitizer replaces malloc";
  long counts[2];
  int k = 0;
  for (const int n : {10, 80}) {
    Model m = default_model();
    m.discretization.segments = n;
    const Inputs u = (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished();
    const Wrench load(1, -2, 0.05);
    const ForwardResult ref = solve_forward(m, u, load, {});
    ASSERT_TRUE(ref.report.converged()) << ref.report.message;
    const ForwardEquilibrium problem(m, u, load);
    auto backend = make_forward_backend("newton");
    Eigen::VectorXd x = ref.state;
    x(0) += 1e-3;  // a few iterations to do
    Eigen::VectorXd start = x;
    ASSERT_TRUE(backend->solve(problem, &x).converged());  // fits the workspace
    x = start;
    const long before = allocations.load();
    const SolveReport rep = backend->solve(problem, &x);
    counts[k++] = allocations.load() - before;
    ASSERT_TRUE(rep.converged()) << rep.message;
    ASSERT_GT(rep.iterations, 0);
  }
  EXPECT_EQ(counts[0], counts[1]);
  // 3 today: the report's history and its message. (9 while newton_solve
  // had vectors of its own and the report was copied to the caller.) A
  // workspace rebuilt per solve would add at least 10 (ForwardData's 6
  // buffers, the 3 limbs' response matrices, the state copy).
  EXPECT_LE(counts[1], 4) << "allocations in a repeated solve";
}

// The O(n) analysis keeps its buffers per thread: once they fit (the same
// n as the thread's last call), a call allocates only O(1) set-up (7 times
// today), as often at n = 200 as at n = 20, in a bent state and in the straight home state
// (closures of rank 2).
TEST(Allocations, ARepeatedAnalysisAllocatesAsOftenAtEveryN) {
  if (!kCountsAllocations) GTEST_SKIP() << "a sanitizer replaces malloc";
  for (const bool straight : {false, true}) {
    SCOPED_TRACE(straight ? "straight home" : "bent");
    long counts[2];
    int k = 0;
    for (const int n : {20, 200}) {
      Model m = default_model();
      m.discretization.segments = n;
      const Inputs u = straight ? straight_configuration(m).inputs
                                : (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished();
      const ForwardResult ref = solve_forward(m, u, Wrench::Zero(), {});
      ASSERT_TRUE(ref.report.converged()) << ref.report.message;
      const ForwardEquilibrium problem(m, u, Wrench::Zero());
      ASSERT_TRUE(analyze_forward_state(problem, ref.state).structured);  // sizes the buffers
      const long before = allocations.load();
      const EquilibriumAnalysis a = analyze_forward_state(problem, ref.state);
      counts[k++] = allocations.load() - before;
      ASSERT_TRUE(a.structured);
    }
    EXPECT_EQ(counts[0], counts[1]);
  }
}

}  // namespace
}  // namespace ppcm
