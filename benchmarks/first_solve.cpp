// First solve against steady state: what a fresh process pays before and
// during its first solve (allocations, first touches, the model's set-up)
// against the same solve repeated in the same process. Prints one JSON
// object, to compare with the solve_time_s that fresh `ppcm forward`
// processes report (with and without `--cold`, README "First solve").
//   ppcm_first_solve [--segments N] [--repeats R] [--prime M]
// --prime M first solves once at M segments (untimed): what remains of the
// first solve's extra time is then due to the model of N segments, not to
// the process.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <sys/resource.h>

#include "ppcm/solvers/forward_solve.hpp"

namespace {

using namespace ppcm;

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int segments = 20, repeats = 200, prime = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--segments")) segments = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--prime")) prime = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (segments < 1 || repeats < 1) {
    std::fprintf(stderr, "--segments and --repeats must be >= 1 (got %d, %d)\n", segments, repeats);
    return 2;
  }
  Model model = default_model();
  if (prime > 0) {
    Model other = model;
    other.discretization.segments = prime;
    (void)solve_forward(other, Inputs::Zero(), Wrench::Zero(), {});
  }
  model.discretization.segments = segments;
  Inputs u;
  u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;  // the forward benchmarks' inputs and load
  const Wrench load(1, -2, 0.05);
  // The process's first solve: continuation from home, as `ppcm forward` does.
  const long faults_before = minor_faults();
  const ForwardResult first = solve_forward(model, u, load, {});
  const long first_faults = minor_faults() - faults_before;
  if (!first.report.converged()) {
    std::fprintf(stderr, "no equilibrium: %s\n", first.report.message.c_str());
    return 1;
  }
  ForwardSolveOptions from_guess;
  from_guess.guess_state = first.state;
  const ForwardResult first_guess = solve_forward(model, u, load, from_guess);
  ForwardSolveOptions from_pose;  // as `ppcm forward --guess-pose` (its CLI test's pose)
  from_pose.guess_pose = Pose(0, 0.248, 0.02);
  const ForwardResult first_pose = solve_forward(model, u, load, from_pose);
  std::vector<double> continuation, guess, pose;
  for (int i = 0; i < repeats; ++i) {
    continuation.push_back(solve_forward(model, u, load, {}).report.time_s);
    guess.push_back(solve_forward(model, u, load, from_guess).report.time_s);
    pose.push_back(solve_forward(model, u, load, from_pose).report.time_s);
  }
  std::printf("{\"segments\": %d, \"repeats\": %d,\n"
              " \"continuation\": {\"first_s\": %.9g, \"steady_s\": %.9g, \"iterations\": %d,\n"
              "   \"first_page_faults\": %ld},\n"
              " \"guess_state\": {\"first_s\": %.9g, \"steady_s\": %.9g, \"iterations\": %d},\n"
              " \"guess_pose\": {\"second_s\": %.9g, \"steady_s\": %.9g, \"iterations\": %d}}\n",
              segments, repeats, first.report.time_s, median(continuation), first.report.iterations, first_faults,
              first_guess.report.time_s, median(guess), first_guess.report.iterations, first_pose.report.time_s,
              median(pose), first_pose.report.iterations);
  return 0;
}
