// Compression study (a study, not a timed test): near-upright, inward- and
// outward-leaning input sets under vertical compressive loads 0..9 N (with a
// small lateral part), solved by `newton` and by `ipopt` both from a guessed
// upright pose (no continuation: the backend's own globalisation is what is
// measured) and by continuation from home. Counts, per solver and start,
// the stable equilibria reached, and the cases where ipopt reaches one and
// newton does not. Writes a markdown table.
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include <CLI/CLI.hpp>

#include "ppcm/solvers/forward_solve.hpp"

using namespace ppcm;

int main(int argc, char** argv) {
  CLI::App app{"ppcm compression study"};
  int segments = 20;
  std::string markdown_out;
  app.add_option("--segments", segments, "segments per strip")->check(CLI::Range(1, 5000));
  app.add_option("--markdown", markdown_out, "write the table as markdown here");
  CLI11_PARSE(app, argc, argv);

  Model model = default_model();
  model.discretization.segments = segments;
  const auto manipulator = make_manipulator(model);
  // q = (-a, 0, a) + skew, psi = lean * (-1, 0, 1) + skew: lean > 0 leans inwards.
  std::vector<Inputs> input_sets;
  for (const double lean : {-0.3, -0.1, 0.1, 0.3})
    for (const double skew : {0.0, 0.01}) {
      Inputs u;
      u << -0.05 + skew, -lean, skew, 0.5 * skew, 0.05, lean + skew;
      input_sets.push_back(u);
    }
  const std::vector<std::string> solvers{"newton", "ipopt"};
  struct Count {
    int stable = 0, cases = 0;
  };
  Count guessed[2], continued[2];
  int newton_misses_guessed = 0, newton_misses_continued = 0;
  std::ostringstream misses;
  for (const Inputs& u : input_sets)
    for (int f = 0; f <= 9; ++f) {
      const Wrench load(0.05 * f, -f, 0.0);
      bool ok_guess[2], ok_cont[2];
      for (int s = 0; s < 2; ++s) {
        ForwardSolveOptions o;
        o.solver = solvers[s];
        o.guess_pose = Pose(0.0, 0.245, 0.0);
        const ForwardResult g = solve_forward(manipulator, u, load, o);
        ok_guess[s] = g.report.converged() && g.analysis.stable;
        o.guess_pose.reset();
        const ForwardResult c = solve_forward(manipulator, u, load, o);
        ok_cont[s] = c.report.converged() && c.analysis.stable;
        guessed[s].stable += ok_guess[s];
        guessed[s].cases += 1;
        continued[s].stable += ok_cont[s];
        continued[s].cases += 1;
      }
      if (ok_guess[1] && !ok_guess[0]) {
        ++newton_misses_guessed;
        misses << "- guessed pose: inputs " << u.transpose() << ", load " << load.transpose() << "\n";
      }
      if (ok_cont[1] && !ok_cont[0]) {
        ++newton_misses_continued;
        misses << "- continuation: inputs " << u.transpose() << ", load " << load.transpose() << "\n";
      }
    }
  std::ostringstream md;
  md << "| start | newton: stable equilibrium | ipopt: stable equilibrium | ipopt yes, newton no |\n"
     << "|---|---|---|---|\n"
     << "| guessed upright pose (0, 0.245, 0) | " << guessed[0].stable << "/" << guessed[0].cases << " | "
     << guessed[1].stable << "/" << guessed[1].cases << " | " << newton_misses_guessed << " |\n"
     << "| continuation from home | " << continued[0].stable << "/" << continued[0].cases << " | "
     << continued[1].stable << "/" << continued[1].cases << " | " << newton_misses_continued << " |\n";
  if (!misses.str().empty()) md << "\nWhere ipopt reaches a stable equilibrium and newton does not:\n" << misses.str();
  std::cout << md.str();
  if (!markdown_out.empty()) std::ofstream(markdown_out) << md.str();
  return 0;
}
