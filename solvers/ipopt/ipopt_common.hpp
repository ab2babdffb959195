// Private to solvers/ipopt/ (it includes Ipopt's headers): what the Ipopt
// backends share. A silent application that reads no option file, one
// Ipopt solve at a time in the process, and Ipopt's return statuses in
// ppcm's terms.
#pragma once

#include <cstddef>
#include <mutex>
#include <sstream>
#include <string>
#include <utility>

#include <IpIpoptApplication.hpp>
#include <IpOptionsList.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include "ppcm/solvers/solve_report.hpp"

namespace ppcm {
namespace ipopt_detail {

// An application that prints nothing: no console journal, print level 0,
// no banner. Null if Ipopt refuses these options. The caller sets its own
// options and then calls initialize_without_option_file.
inline Ipopt::SmartPtr<Ipopt::IpoptApplication> new_silent_application() {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
  Ipopt::OptionsList& o = *app->Options();
  if (!(o.SetIntegerValue("print_level", 0) && o.SetStringValue("sb", "yes"))) return nullptr;
  return app;
}

// Initialize from an empty stream: no ipopt.opt is read from the working
// directory, so the options are the backend's alone.
inline bool initialize_without_option_file(Ipopt::IpoptApplication& app) {
  std::istringstream no_option_file;
  return app.Initialize(no_option_file) == Ipopt::Solve_Succeeded;
}

// A silent application with the options set(OptionsList&, args...) sets,
// initialised without an option file; null if Ipopt refuses any of them.
template <typename SetOptions, typename... Args>
Ipopt::SmartPtr<Ipopt::IpoptApplication> configured_application(SetOptions&& set, Args&&... args) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new_silent_application();
  if (!Ipopt::IsValid(app) || !set(*app->Options(), std::forward<Args>(args)...) ||
      !initialize_without_option_file(*app))
    return nullptr;
  return app;
}

// OptimizeTNLP, one at a time in the process: Debian's Ipopt factorises with
// MUMPS, which keeps global state. The mutex is a function-local static of an
// inline function, hence one for every backend in the program.
inline std::mutex& ipopt_mutex() {
  static std::mutex m;
  return m;
}
inline Ipopt::ApplicationReturnStatus optimize_serialised(Ipopt::IpoptApplication& app,
                                                          const Ipopt::SmartPtr<Ipopt::TNLP>& tnlp) {
  std::lock_guard<std::mutex> lock(ipopt_mutex());
  return app.OptimizeTNLP(tnlp);
}

// ReOptimizeTNLP under the same lock: the TNLP is the one of the
// application's last OptimizeTNLP, its structure unchanged.
inline Ipopt::ApplicationReturnStatus reoptimize_serialised(Ipopt::IpoptApplication& app,
                                                            const Ipopt::SmartPtr<Ipopt::TNLP>& tnlp) {
  std::lock_guard<std::mutex> lock(ipopt_mutex());
  return app.ReOptimizeTNLP(tnlp);
}

// A bound Ipopt does not see (beyond nlp_lower/upper_bound_inf = -/+1e19).
inline constexpr double kNoBound = 2e19;

// Ipopt's iteration count of the application's last solve; `fallback` where
// it kept no statistics.
inline int iteration_count(Ipopt::IpoptApplication& app, std::size_t fallback) {
  const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app.Statistics();
  return Ipopt::IsValid(stats) ? stats->IterationCount() : static_cast<int>(fallback);
}

// Ipopt's own test passed (the caller still judges the point it returns).
inline bool succeeded(Ipopt::ApplicationReturnStatus s) {
  return s == Ipopt::Solve_Succeeded || s == Ipopt::Solved_To_Acceptable_Level;
}

inline const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "unknown status";
}

// "Ipopt ended with <status> after <n> iteration(s)".
inline std::string ended_after(Ipopt::ApplicationReturnStatus s, int iterations) {
  std::ostringstream os;
  os << "Ipopt ended with " << status_name(s) << " after " << iterations << " iteration"
     << (iterations == 1 ? "" : "s");
  return os.str();
}

// How an unsuccessful Ipopt run ends in ppcm's terms.
inline SolveStatus failure_status(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded: return SolveStatus::kIterationLimit;
    case Ipopt::Infeasible_Problem_Detected: return SolveStatus::kInfeasible;
    case Ipopt::Search_Direction_Becomes_Too_Small:
    case Ipopt::Diverging_Iterates:
    case Ipopt::Feasible_Point_Found:
    case Ipopt::User_Requested_Stop: return SolveStatus::kNoProgress;
    case Ipopt::Invalid_Option: return SolveStatus::kInvalidOptions;
    default: return SolveStatus::kNumericalFailure;  // restoration / step / degrees of freedom / numbers / errors
  }
}

}  // namespace ipopt_detail
}  // namespace ppcm
