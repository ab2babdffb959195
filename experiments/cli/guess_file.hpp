// --guess FILE: the state of an equilibrium written by `ppcm forward`,
// `modes` or `path` (--json), read back to restart a solve from exactly its
// joint angles, tip wrenches and pose.
#pragma once

#include <string>

#include <Eigen/Core>

#include "ppcm/core/model.hpp"

namespace ppcm::cli {

// path: a file, or "-" for stdin. The equilibrium taken: the object itself
// (forward, inverse), its "end" (path), or its first mode (modes: the
// stable one of least energy). Throws UsageError naming the file and what
// is wrong (unreadable, no equilibrium in it, another number of segments).
Eigen::VectorXd read_guess_state(const std::string& path, const Model& model);

}  // namespace ppcm::cli
