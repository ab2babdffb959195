// Private to solvers/nlopt/ (included by its .cpp files only, so that
// nlopt.h stays out of every public header): ownership of an nlopt_opt,
// the message for a refused set-up and whether a run ended by NLopt's own
// tests, shared by the NLopt backends.
#pragma once

#include <memory>
#include <sstream>
#include <string>
#include <type_traits>

#include <nlopt.h>

namespace ppcm::nlopt_detail {

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using OptHandle = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

// "NLopt refused the set-up: <code> (<NLopt's own message>)".
inline std::string refused_setup_message(nlopt_opt opt, nlopt_result code) {
  std::ostringstream os;
  os << "NLopt refused the set-up: " << nlopt_result_to_string(code);
  if (const char* err = opt ? nlopt_get_errmsg(opt) : nullptr) os << " (" << err << ")";
  return os.str();
}

// NLopt ended by one of its own convergence tests (not a budget, a forced
// stop or an error): SUCCESS, XTOL_REACHED, FTOL_REACHED, ROUNDOFF_LIMITED.
inline bool ended_by_own_tests(nlopt_result r) {
  return r == NLOPT_SUCCESS || r == NLOPT_XTOL_REACHED || r == NLOPT_FTOL_REACHED || r == NLOPT_ROUNDOFF_LIMITED;
}

}  // namespace ppcm::nlopt_detail
