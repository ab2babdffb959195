// Inputs and loads the tests share: the bent, loaded inputs most of them
// use, and a few more loaded, bent equilibria within the limits.
#pragma once

#include <initializer_list>
#include <vector>

#include "ppcm/core/model.hpp"

namespace ppcm::test {

inline Inputs make_inputs(std::initializer_list<double> v) {
  Inputs u;
  int i = 0;
  for (double x : v) u(i++) = x;
  return u;
}

struct InputsAndLoad {
  Inputs u;
  Wrench load;
};

// Three loaded, bent equilibria within the limits (the first: the
// benchmarks' inputs and load).
inline std::vector<InputsAndLoad> three_bent_equilibria() {
  return {{make_inputs({-0.06, 0.3, 0.0, 0.1, 0.05, -0.2}), Wrench(1.0, -2.0, 0.05)},
          {make_inputs({-0.05, 0.2, 0.02, -0.1, 0.06, 0.1}), Wrench(0.5, -1.0, 0.0)},
          {make_inputs({-0.04, -0.2, 0.01, 0.15, 0.04, -0.1}), Wrench(-1.0, -1.5, -0.02)}};
}

}  // namespace ppcm::test
