// The Python module `ppcm`: every command of the `ppcm` tool, run through
// the tool's own option parsing and JSON builders (ppcm_cli) and returned as
// a dict, so that keys, values and messages cannot drift from the CLI.
#include <cmath>
#include <functional>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "arguments.hpp"
#include "commands.hpp"
#include "json_python.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/registry.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace ppcm::python {
namespace {

// ---- Python values -> the text the CLI parses --------------------------

std::string type_name(py::handle value) { return py::str(py::type::of(value).attr("__name__")); }

// As Python writes it (repr: the shortest text that reads back as v, so the
// CLI's strtod gets the same double), which is how messages show it.
std::string number_text(double v) { return py::repr(py::float_(v)); }

// A str goes to the CLI as it is; a number or any array-like of numbers is
// written comma-separated (as floats), so that the CLI's own parser checks
// the count and the finiteness and words the message.
std::optional<std::string> numbers_option(py::handle value, const char* name) {
  if (value.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  py::array_t<double> flat;
  try {
    flat = py::module_::import("numpy").attr("asarray")(value, "dtype"_a = "float64").attr("ravel")();
  } catch (py::error_already_set& e) {
    py::raise_from(e, PyExc_TypeError, (std::string(name) + ": expected numbers (got " + type_name(value) + ")").c_str());
    throw py::error_already_set();
  }
  std::string text;
  for (py::ssize_t i = 0; i < flat.size(); ++i) text += (i ? "," : "") + number_text(flat.at(i));
  return text;
}

std::string required_numbers(py::handle value, const char* name, const char* flag) {
  const auto text = numbers_option(value, name);
  if (!text) throw py::value_error(std::string(flag) + " is required");  // CLI11's words
  return *text;
}

// Whole numbers (segments, steps): an int as its digits; anything else as a
// number, for the CLI to refuse ("20.5") with its message.
std::optional<std::string> whole_option(py::handle value, const char* name) {
  if (!value.is_none() && !py::isinstance<py::bool_>(value) && PyIndex_Check(value.ptr()))
    return py::str(py::module_::import("operator").attr("index")(value)).cast<std::string>();
  return numbers_option(value, name);
}

// A choice (solver, objective, search): None keeps the CLI's default.
void set_text(std::string& field, py::handle value, const char* name) {
  if (value.is_none()) return;
  if (!py::isinstance<py::str>(value)) throw py::type_error(std::string(name) + ": expected a str (got " + type_name(value) + ")");
  field = value.cast<std::string>();
}

bool is_path(py::handle value) { return py::isinstance<py::str>(value) || py::hasattr(value, "__fspath__"); }
std::string path_text(py::handle value) { return py::module_::import("os").attr("fsdecode")(value).cast<std::string>(); }

// ---- the model ---------------------------------------------------------

struct ModelChoice {
  cli::CommonOptions common;          // the file (if any), the overrides, --json
  std::optional<nlohmann::json> dict;  // a model given as a dict instead of a file
};

ModelChoice model_choice(py::handle model, py::handle segments, bool axial_compliance) {
  ModelChoice c;
  c.common.json = true;
  c.common.segments = whole_option(segments, "segments");
  c.common.axial_compliance = axial_compliance;
  if (model.is_none()) return c;
  if (py::isinstance<py::dict>(model)) c.dict = to_json(model, "model");
  else if (is_path(model)) c.common.model_file = path_text(model);
  else throw py::type_error("model: expected None, a dict or the path of a model JSON file (got " + type_name(model) + ")");
  return c;
}

// cli::load_model for a dict: model_from_json checks it as it checks a
// file's content. ADAPTER: the two overrides repeat cli::load_model, which
// does not expose applying them to a model it did not read.
Model load_model(const ModelChoice& c) {
  if (!c.dict) return cli::load_model(c.common);
  Model m = model_from_json(*c.dict);
  if (c.common.segments) m.discretization.segments = cli::parse_int("--segments", *c.common.segments, 1, 5000);
  if (c.common.axial_compliance) m.discretization.axial_compliance = true;
  return m;
}

// ---- running a command as main.cpp does --------------------------------

// Ipopt's MUMPS is not thread-safe, and a dict guess borrows std::cin: one
// command at a time, with the GIL released so that other threads run.
std::mutex command_mutex;

// ADAPTER: a dict guess reaches read_guess_state as "--guess -", its text in
// place of stdin (read_guess_state takes only a path).
class StdinFrom {
 public:
  explicit StdinFrom(const std::optional<std::string>& text) {
    if (!text) return;
    text_.str(*text);
    state_ = std::cin.rdstate();
    saved_ = std::cin.rdbuf(text_.rdbuf());
  }
  ~StdinFrom() {
    if (!saved_) return;
    std::cin.rdbuf(saved_);
    std::cin.clear(state_);
  }
  StdinFrom(const StdinFrom&) = delete;
  StdinFrom& operator=(const StdinFrom&) = delete;

 private:
  std::istringstream text_;
  std::streambuf* saved_ = nullptr;
  std::ios::iostate state_{};
};

using Command = std::function<int(const Model&, const cli::CommonOptions&, std::ostream&)>;

struct CommandOutput {
  int exit_status = 0;
  std::string json_text;
};

// main.cpp's catch clauses: exit 2 becomes ValueError with the line the CLI
// prints after "ppcm: ", anything else RuntimeError "internal error: ...".
CommandOutput run_command(const ModelChoice& choice, const std::optional<std::string>& stdin_text,
                          const Command& command) {
  std::optional<std::string> usage_error;  // exit 2
  std::string internal_error;
  {
    py::gil_scoped_release no_gil;
    std::lock_guard<std::mutex> one_at_a_time(command_mutex);
    try {
      const StdinFrom stdin_from(stdin_text);
      const Model model = load_model(choice);
      std::ostringstream out;
      const int status = command(model, choice.common, out);
      return {status, out.str()};
    } catch (const cli::UsageError& e) {
      usage_error = e.what();
    } catch (const ModelError& e) {
      usage_error = std::string("invalid model: ") + e.what();
    } catch (const InputError& e) {
      usage_error = e.what();
    } catch (const std::exception& e) {
      internal_error = std::string("internal error: ") + e.what();
    }
  }
  if (usage_error) throw py::value_error(*usage_error);
  throw std::runtime_error(internal_error);
}

// Exit 1 (a valid question without an acceptable answer): the dict with its
// status, as the CLI prints it; with check=True, SolveError carrying it.
py::object answer(const CommandOutput& output, bool check) {
  const py::object result = to_python(nlohmann::ordered_json::parse(output.json_text));
  if (output.exit_status == 0 || !check) return result;
  const py::object error_type = py::module_::import("ppcm").attr("SolveError");
  const std::string what = result["status"].cast<std::string>() + ": " + result["message"].cast<std::string>();
  py::object error = error_type(what);
  error.attr("result") = result;
  PyErr_SetObject(error_type.ptr(), error.ptr());
  throw py::error_already_set();
}

// --guess-pose, --guess (a path, or a dict: a forward/inverse/modes/path
// answer), --bending, --solver. Returns the stdin text of a dict guess.
std::optional<std::string> set_start(cli::StartArgs& start, py::handle solver, py::handle guess_pose, py::handle guess,
                                     py::handle bending) {
  set_text(start.solver, solver, "solver");
  start.guess_pose = numbers_option(guess_pose, "guess_pose");
  start.bending = numbers_option(bending, "bending");
  if (guess.is_none()) return std::nullopt;
  if (is_path(guess)) {
    start.guess_file = path_text(guess);
    return std::nullopt;
  }
  if (!py::isinstance<py::dict>(guess))
    throw py::type_error("guess: expected a path or an answer dict (got " + type_name(guess) + ")");
  start.guess_file = "-";
  return to_json(guess, "guess").dump();
}

// ---- the commands ------------------------------------------------------

py::object model(py::object model, py::object segments, bool axial_compliance) {
  return answer(run_command(model_choice(model, segments, axial_compliance), std::nullopt,
                            [](const Model& m, const cli::CommonOptions&, std::ostream& out) { return cli::run_model(m, out); }),
                false);
}

py::object forward(py::object inputs, py::object load, py::object solver, py::object guess_pose, py::object guess,
                   py::object bending, py::object time_limit, py::object model, py::object segments,
                   bool axial_compliance, bool check) {
  cli::ForwardArgs args;
  args.inputs = required_numbers(inputs, "inputs", "--inputs");
  args.load = numbers_option(load, "load");
  args.time_limit = numbers_option(time_limit, "time_limit");
  const auto stdin_text = set_start(args.start, solver, guess_pose, guess, bending);
  return answer(run_command(model_choice(model, segments, axial_compliance), stdin_text,
                            [&](const Model& m, const cli::CommonOptions& c, std::ostream& out) {
                              return cli::run_forward(m, c, args, out);
                            }),
                check);
}

py::object inverse(py::object pose, py::object load, py::object objective, py::object target_stiffness,
                   py::object direction, py::object start_inputs, py::object solver, py::object search,
                   py::object time_limit, py::object model, py::object segments, bool axial_compliance, bool check) {
  cli::InverseArgs args;
  args.pose = required_numbers(pose, "pose", "--pose");
  args.load = numbers_option(load, "load");
  set_text(args.objective, objective, "objective");
  args.target_stiffness = numbers_option(target_stiffness, "target_stiffness");  // a 3x3 array is read by rows
  args.direction = numbers_option(direction, "direction");
  args.start_inputs = numbers_option(start_inputs, "start_inputs");
  set_text(args.solver, solver, "solver");
  set_text(args.search, search, "search");
  args.time_limit = numbers_option(time_limit, "time_limit");
  return answer(run_command(model_choice(model, segments, axial_compliance), std::nullopt,
                            [&](const Model& m, const cli::CommonOptions& c, std::ostream& out) {
                              return cli::run_inverse(m, c, args, out);
                            }),
                check);
}

py::object modes(py::object inputs, py::object load, py::object solver, py::object time_limit, py::object model,
                 py::object segments, bool axial_compliance, bool check) {
  cli::ModesArgs args;
  args.inputs = required_numbers(inputs, "inputs", "--inputs");
  args.load = numbers_option(load, "load");
  set_text(args.solver, solver, "solver");
  args.time_limit = numbers_option(time_limit, "time_limit");
  return answer(run_command(model_choice(model, segments, axial_compliance), std::nullopt,
                            [&](const Model& m, const cli::CommonOptions& c, std::ostream& out) {
                              return cli::run_modes(m, c, args, out);
                            }),
                check);
}

py::object path(py::object inputs, py::object load, py::object to_inputs, py::object to_load, py::object steps,
                py::object time_limit, py::object solver, py::object guess_pose, py::object guess, py::object bending,
                py::object model, py::object segments, bool axial_compliance, bool check) {
  cli::PathArgs args;
  args.inputs = required_numbers(inputs, "inputs", "--inputs");
  args.load = numbers_option(load, "load");
  args.to_inputs = numbers_option(to_inputs, "to_inputs");
  args.to_load = numbers_option(to_load, "to_load");
  args.steps = whole_option(steps, "steps");
  args.time_limit = numbers_option(time_limit, "time_limit");
  const auto stdin_text = set_start(args.start, solver, guess_pose, guess, bending);
  return answer(run_command(model_choice(model, segments, axial_compliance), stdin_text,
                            [&](const Model& m, const cli::CommonOptions& c, std::ostream& out) {
                              return cli::run_path(m, c, args, out);
                            }),
                check);
}

py::object stiffness_range(py::object pose, py::object load, py::object direction, bool samples,
                           py::object time_limit, py::object model, py::object segments, bool axial_compliance,
                           bool check) {
  cli::StiffnessRangeArgs args;
  args.pose = required_numbers(pose, "pose", "--pose");
  args.load = numbers_option(load, "load");
  args.direction = numbers_option(direction, "direction");
  args.samples = samples;
  args.time_limit = numbers_option(time_limit, "time_limit");
  return answer(run_command(model_choice(model, segments, axial_compliance), std::nullopt,
                            [&](const Model& m, const cli::CommonOptions& c, std::ostream& out) {
                              return cli::run_stiffness_range(m, c, args, out);
                            }),
                check);
}

const char* const kModuleDoc = R"doc(Kinetostatics of the planar 3-PRFlex parallel continuum manipulator.

Each function is one command of the `ppcm` tool, answered by the tool's own
code: its options are the CLI flags (to_load for --to-load), and it returns
the dict that `ppcm <command> --json` prints, with the same keys, in the
same order, with the same values. Lists of numbers are numpy arrays (1-D),
lists of equally long lists of numbers 2-D arrays (rows as in the JSON:
stiffness[i, j] = K_ij, tip_wrenches[limb], limbs[k]["points"][i] = (x, y)),
null is None. SI units: m, rad, N, N m.

Option values: a number or an array-like of numbers (written to the CLI's
parser shortest-round-trip, so the doubles are exact), or a str exactly as
the CLI takes it ("0,0.24,0"). Options left None take the CLI's defaults.
`model` is None (the embedded default), a dict (as ppcm.model() returns
it) or the path of a model JSON file; `segments` and `axial_compliance`
override it as --segments and --axial-compliance do.

Errors:
  ValueError    bad input, exactly where the CLI exits 2, with the line it
                prints after "ppcm: " (it names the CLI flag, e.g.
                "--inputs takes 6 comma-separated values (got 5 in '...')",
                "invalid model: ...").
  TypeError     a value that is no number, str, path or dict.
  RuntimeError  "internal error: ..." (the CLI's internal_error).
  SolveError    only with check=True, see below.

A valid question without an acceptable answer (the CLI's exit 1) returns
the dict the CLI prints: its "status" is not "converged" (for example
"unstable", "no_progress", "infeasible", "time_limit"), "message" says why,
and every key that would hold an answer is None (inverse shows its best
point with meets_request False, as the CLI does). Check result["status"],
or pass check=True to raise ppcm.SolveError (a RuntimeError) instead; its
`result` attribute holds that dict.

Stiffness and stability are keys of every equilibrium (forward, inverse,
each mode, path "end"): stiffness (K, None when C is singular),
compliance (C), stable, stability_margin, unique.

time_limit=S (every solving command, as --time-limit S): the solvers stop
at {share} % of S and the answer says time_limit, as in the CLI. The CLI's hard
stop at S (which ends its process when an uninterruptible step outlasts S,
printing only status and message) is not used here: a command returns when
it ends, possibly after S.

Commands run one at a time (Ipopt's MUMPS is not thread-safe); the GIL is
released while they run, and they cannot be interrupted by Ctrl-C.
)doc";

}  // namespace
}  // namespace ppcm::python

PYBIND11_MODULE(ppcm, m) {
  using namespace ppcm::python;
  std::string doc = kModuleDoc;
  doc.replace(doc.find("{share}"), 7, std::to_string(static_cast<int>(std::lround(100 * ppcm::cli::kSolveShareOfTimeLimit))));
  m.doc() = doc;
  m.attr("__version__") = PPCM_VERSION;
  m.attr("SolveError") = py::reinterpret_steal<py::object>(PyErr_NewExceptionWithDoc(
      "ppcm.SolveError", "A solve without an acceptable answer (check=True); .result is the CLI's dict.",
      PyExc_RuntimeError, nullptr));

  m.def("model", &model, "model"_a = py::none(), py::kw_only(), "segments"_a = py::none(), "axial_compliance"_a = false,
        "The model as `ppcm model` prints it (the template of model files): the default, a dict or a file,\n"
        "checked as --model checks it, with the overrides applied.");
  m.def("forward", &forward, "inputs"_a, "load"_a = py::none(), py::kw_only(), "solver"_a = py::none(),
        "guess_pose"_a = py::none(), "guess"_a = py::none(), "bending"_a = py::none(), "time_limit"_a = py::none(),
        "model"_a = py::none(), "segments"_a = py::none(), "axial_compliance"_a = false, "check"_a = false,
        "`ppcm forward --json`: the equilibrium at inputs (q1, psi1, q2, psi2, q3, psi3) [m, rad] under the load\n"
        "(fx, fy, mz) [N, N m] on the platform origin. guess_pose (x, y, phi), guess (a path, or an answer dict\n"
        "of forward, inverse, modes or path, read as '--guess -') or bending (s1, s2, s3) choose the start;\n"
        "solver: one of ppcm.forward_solvers().");
  m.def("inverse", &inverse, "pose"_a, "load"_a = py::none(), py::kw_only(), "objective"_a = py::none(),
        "target_stiffness"_a = py::none(), "direction"_a = py::none(), "start_inputs"_a = py::none(),
        "solver"_a = py::none(), "search"_a = py::none(), "time_limit"_a = py::none(), "model"_a = py::none(),
        "segments"_a = py::none(), "axial_compliance"_a = false, "check"_a = false,
        "`ppcm inverse --json`: inputs holding the platform at pose (x, y, phi) under the load. objective: one of\n"
        "ppcm.objectives() (target-stiffness needs target_stiffness, 9 values or a 3x3 array by rows;\n"
        "max-stiffness needs direction); solver: one of ppcm.inverse_solvers(); search: auto, local or global.");
  m.def("modes", &modes, "inputs"_a, "load"_a = py::none(), py::kw_only(), "solver"_a = py::none(),
        "time_limit"_a = py::none(), "model"_a = py::none(), "segments"_a = py::none(), "axial_compliance"_a = false,
        "check"_a = false, "`ppcm modes --json`: every equilibrium found at the inputs and load (working modes).");
  m.def("path", &path, "inputs"_a, "load"_a = py::none(), py::kw_only(), "to_inputs"_a = py::none(),
        "to_load"_a = py::none(), "steps"_a = py::none(), "time_limit"_a = py::none(), "solver"_a = py::none(),
        "guess_pose"_a = py::none(), "guess"_a = py::none(), "bending"_a = py::none(), "model"_a = py::none(),
        "segments"_a = py::none(), "axial_compliance"_a = false, "check"_a = false,
        "`ppcm path --json`: the quasi-static path from (inputs, load) at t = 0 to (to_inputs, to_load) at t = 1,\n"
        "with its folds, branch points and snaps. The start options are forward's.");
  m.def("stiffness_range", &stiffness_range, "pose"_a, "load"_a = py::none(), py::kw_only(),
        "direction"_a = py::none(), "samples"_a = false, "time_limit"_a = py::none(), "model"_a = py::none(),
        "segments"_a = py::none(), "axial_compliance"_a = false, "check"_a = false,
        "`ppcm stiffness-range --json`: least and greatest stiffness along x, y, phi (and direction) over the\n"
        "stable actuations holding the pose; samples=True also lists every stable sampled equilibrium.");
  m.def("forward_solvers", &ppcm::forward_backend_names, "The forward backends (solver of forward, modes, path).");
  m.def("inverse_solvers", &ppcm::inverse_backend_names, "The inverse backends (solver of inverse).");
  m.def("objectives", &ppcm::objective_names, "The objectives of inverse.");
}
