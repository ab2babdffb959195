// Fuzzing what enters ppcm from outside, seeded (kSeed, printed; the
// environment variable PPCM_FUZZ_SEED replays another seed):
//   - model files, in-process: mutated JSON trees through model_from_json and
//     mutated text through load_model_file. Each case must give a valid model
//     whose numbers (and strip stiffnesses) are finite, or throw ModelError
//     with a one-line message; anything else (another exception, a crash) fails;
//   - the `ppcm` tool as a process: mutated command lines, mutated model files
//     and mutated --guess files. Each run must exit 0, 1 or 2 (no signal, no
//     hang); exit 2 prints exactly one line on stderr and nothing on stdout;
//     with --json, exit 0 and 1 print exactly one JSON object; a converged
//     answer holds no NaN or infinity (which nlohmann writes as null).
// The case counts are printed and recorded as test properties.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ppcm/core/model_json.hpp"

namespace {

using nlohmann::json;

constexpr std::uint64_t kSeed = 20240613;

std::uint64_t seed() {
  const char* s = std::getenv("PPCM_FUZZ_SEED");
  return s ? std::strtoull(s, nullptr, 10) : kSeed;
}

// Deterministic for a seed on every platform (no std distributions).
struct Random {
  std::mt19937_64 engine;
  explicit Random(std::uint64_t s) : engine(s) {}
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(engine() % n); }
  bool chance(double p) { return static_cast<double>(engine() >> 11) * 0x1.0p-53 < p; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * static_cast<double>(engine() >> 11) * 0x1.0p-53; }
  template <class T>
  const T& pick(const std::vector<T>& v) { return v[below(v.size())]; }
};

std::string temp_path(const std::string& name) {
  return "/tmp/ppcm_fuzz_" + std::to_string(getpid()) + "_" + name;
}
void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

// Failures are counted; the first few are reported in full, with the case.
struct Failures {
  int count = 0;
  void add(const std::string& what) {
    if (++count <= 10) ADD_FAILURE() << what;
  }
};

// --- mutating JSON --------------------------------------------------------

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

std::vector<json> extreme_values() {
  return {json(0.0), json(-0.0), json(-1.0), json(1e308), json(-1e308), json(1e-308), json(4.9e-324), json(1e154),
          json(kNaN), json(kInf), json(-kInf), json(std::int64_t{2147483648}), json(std::int64_t{-2147483649}),
          json(std::uint64_t{18446744073709551615u}), json(5000), json(5001), json(0.5), json(1e-12), json(1e12)};
}
std::vector<json> wrong_types() {
  return {json("0.25"), json(true), json(nullptr), json::object(), json::array(), json::array({1, 2}),
          json{{"a", 1}}, json("")};
}

// The JSON pointer of every node but the root.
void collect_paths(const json& j, const json::json_pointer& at, std::vector<json::json_pointer>* out) {
  if (j.is_object()) {
    for (const auto& item : j.items()) {
      out->push_back(at / item.key());
      collect_paths(item.value(), at / item.key(), out);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) {
      out->push_back(at / i);
      collect_paths(j[i], at / i, out);
    }
  }
}

enum Mutation { kDeleteKey, kWrongType, kExtremeValue, kArrayLength, kUnknownKey, kNotAnObject };
const char* const kMutationNames[] = {"deleted key",   "wrong type",  "extreme value",
                                      "array length", "unknown key", "not an object"};

// Applies one mutation somewhere in j; returns what it did.
std::string mutate(json& j, Mutation kind, Random& rng) {
  std::vector<json::json_pointer> paths;
  collect_paths(j, json::json_pointer(), &paths);
  if (kind == kNotAnObject || paths.empty()) {
    j = rng.pick(std::vector<json>{json::array(), json(3), json("model"), json(nullptr), json::array({j})});
    return "root replaced";
  }
  const json::json_pointer p = rng.pick(paths);
  switch (kind) {
    case kDeleteKey: {
      json& parent = j[p.parent_pointer()];
      if (parent.is_object()) parent.erase(p.back());
      else parent.erase(static_cast<std::size_t>(std::stoul(p.back())));
      return "deleted " + p.to_string();
    }
    case kWrongType:
      j[p] = rng.pick(wrong_types());
      return "wrong type at " + p.to_string();
    case kExtremeValue:
      j[p] = rng.pick(extreme_values());
      return p.to_string() + " = " + j[p].dump();
    case kArrayLength: {  // of p or of any array that holds it
      std::vector<json::json_pointer> arrays;
      for (json::json_pointer a = p;; a = a.parent_pointer()) {
        if (j[a].is_array()) arrays.push_back(a);
        if (a.empty()) break;
      }
      if (arrays.empty()) return "no array around " + p.to_string();
      const json::json_pointer a = rng.pick(arrays);
      json& arr = j[a];
      if (arr.empty() || rng.chance(0.4)) arr.push_back(arr.empty() ? json(0.0) : arr.back());
      else if (rng.chance(0.7)) arr.erase(arr.size() - 1);
      else arr = json::array();
      return "length of " + a.to_string() + " = " + std::to_string(arr.size());
    }
    case kUnknownKey: {
      json::json_pointer o = p;
      while (!o.empty() && !j[o].is_object()) o = o.parent_pointer();
      if (!j[o].is_object()) return "no object near " + p.to_string();
      j[o]["unexpected"] = 1;
      return "unknown key under " + o.to_string();
    }
    default:
      return "";
  }
}

// Text-level damage to a serialised file.
std::string damage_text(std::string text, Random& rng, std::string* what) {
  const std::vector<std::string> tokens = {"1e999", "-1e999", "NaN", "Infinity", "\"", "{", "}", "[", "]", ",", ":",
                                           "\xff", std::string(1, '\0'), "//", "1e-400", "\xef\xbb\xbf", "null"};
  switch (rng.below(5)) {
    case 0:
      *what = "empty file";
      return "";
    case 1: {
      const std::size_t at = rng.below(text.size());
      *what = "truncated at " + std::to_string(at);
      return text.substr(0, at);
    }
    case 2: {
      const std::size_t at = rng.below(text.size());
      text[at] = static_cast<char>(rng.below(256));
      *what = "byte " + std::to_string(at) + " replaced";
      return text;
    }
    case 3: {
      const std::size_t at = rng.below(text.size()), n = 1 + rng.below(20);
      *what = "bytes " + std::to_string(at) + "+" + std::to_string(n) + " deleted";
      return text.erase(at, n);
    }
    default: {
      const std::size_t at = rng.below(text.size() + 1);
      const std::string& t = rng.pick(tokens);
      *what = "token inserted at " + std::to_string(at);
      return text.insert(at, t);
    }
  }
}

// Two templates: one strip object for all, and a list of three strips.
const std::vector<json>& model_templates() {
  static const std::vector<json> templates = [] {
    ppcm::Model m = ppcm::default_model();
    json shared = json::parse(ppcm::model_to_json(m).dump());
    m.strips[1].length = 0.26;
    m.strips[2].thickness = 0.0004;
    json listed = json::parse(ppcm::model_to_json(m).dump());
    listed["discretization"].erase("axial_compliance");  // optional: default false
    return std::vector<json>{shared, listed};
  }();
  return templates;
}

json mutated_model(Random& rng, std::string* what, Mutation* first) {
  json j = rng.pick(model_templates());
  const int n = 1 + static_cast<int>(rng.below(3));
  for (int i = 0; i < n; ++i) {
    const Mutation kind = rng.chance(0.02) ? kNotAnObject : static_cast<Mutation>(rng.below(kNotAnObject));
    if (i == 0) *first = kind;
    *what += (i ? "; " : "") + mutate(j, kind, rng);
  }
  return j;
}

// --- checking a parse -----------------------------------------------------

bool finite_and_positive(double v) { return std::isfinite(v) && v > 0; }

// Empty when m is usable: validate() passes, every number is finite, the
// strip stiffnesses are finite and positive, and it reads back unchanged.
std::string model_problem(const ppcm::Model& m) {
  try {
    ppcm::validate(m);
  } catch (const ppcm::ModelError& e) {
    return std::string("returned a model that validate() refuses: ") + e.what();
  }
  bool finite = std::isfinite(m.prismatic_limits.min) && std::isfinite(m.prismatic_limits.max) &&
                std::isfinite(m.revolute_limits.min) && std::isfinite(m.revolute_limits.max) &&
                std::isfinite(m.drive.wheel_radius) && std::isfinite(m.drive.passive_radius);
  for (int i = 0; i < ppcm::kNumLimbs; ++i) {
    const ppcm::StripProperties& s = m.strips[i];
    finite = finite && finite_and_positive(s.bending_stiffness()) && finite_and_positive(s.axial_stiffness()) &&
             std::isfinite(s.length) && m.rails[i].origin.allFinite() && m.rails[i].direction.allFinite() &&
             m.attachments[i].allFinite() && std::isfinite(m.clamp_angles[i]);
  }
  if (!finite) return "returned a model with a non-finite number or stiffness";
  const json written = json::parse(ppcm::model_to_json(m).dump());
  try {
    if (ppcm::model_to_json(ppcm::model_from_json(written)) != ppcm::model_to_json(m))
      return "the accepted model does not read back unchanged";
  } catch (const std::exception& e) {
    return std::string("the accepted model, written, is refused: ") + e.what();
  }
  return "";
}

// One parse: true if accepted. A failure is anything but a usable model or
// a ModelError with a non-empty one-line message.
template <class Parse>
bool check_parse(Parse&& parse, const std::string& case_text, Failures& failures) {
  try {
    const ppcm::Model m = parse();
    const std::string problem = model_problem(m);
    if (!problem.empty()) failures.add(case_text + ": " + problem);
    return true;
  } catch (const ppcm::ModelError& e) {
    const std::string message = e.what();
    if (message.empty() || message.find('\n') != std::string::npos)
      failures.add(case_text + ": the ModelError message is not one line: '" + message + "'");
  } catch (const std::exception& e) {
    failures.add(case_text + ": threw something else than ModelError: " + e.what());
  }
  return false;
}

TEST(FuzzModelFiles, TheParserReturnsAUsableModelOrThrowsModelError) {
  Random rng(seed());
  Failures failures;
  constexpr int kTreeCases = 12000, kTextCases = 4000;
  std::map<std::string, std::array<int, 2>> by_kind;  // first mutation -> {accepted, refused}
  for (int c = 0; c < kTreeCases; ++c) {
    std::string what;
    Mutation first = kDeleteKey;
    const json j = mutated_model(rng, &what, &first);
    const bool ok = check_parse([&] { return ppcm::model_from_json(j); }, "tree case " + std::to_string(c) + " (" + what + ")",
                                failures);
    ++by_kind[kMutationNames[first]][ok ? 0 : 1];
  }
  const std::string path = temp_path("model.json");
  for (int c = 0; c < kTextCases; ++c) {
    std::string what, tree_what;
    Mutation first = kDeleteKey;
    // Half from an intact template: damaged text then meets valid values.
    const json j = rng.chance(0.5) ? rng.pick(model_templates()) : mutated_model(rng, &tree_what, &first);
    const std::string text = damage_text(j.dump(rng.chance(0.5) ? 2 : -1), rng, &what);
    write_text(path, text);
    const bool ok = check_parse([&] { return ppcm::load_model_file(path); }, "text case " + std::to_string(c) + " (" + what + ")",
                                failures);
    ++by_kind["damaged text"][ok ? 0 : 1];
  }
  std::remove(path.c_str());
  // Paths that are not readable files.
  int io_cases = 0;
  for (const std::string& bad : {std::string("/nonexistent/model.json"), std::string("/tmp"), std::string("")}) {
    check_parse([&] { return ppcm::load_model_file(bad); }, "path '" + bad + "'", failures);
    ++io_cases;
  }

  const int total = kTreeCases + kTextCases + io_cases;
  std::cout << "[fuzz] model files, seed " << seed() << ": " << total << " cases (" << kTreeCases << " JSON trees, "
            << kTextCases << " damaged texts, " << io_cases << " unreadable paths), " << failures.count << " failures\n";
  for (const auto& [kind, n] : by_kind)
    std::cout << "[fuzz]   " << kind << ": " << n[0] << " accepted, " << n[1] << " refused\n";
  RecordProperty("seed", std::to_string(seed()));
  RecordProperty("cases", total);
  EXPECT_EQ(failures.count, 0);
  EXPECT_GE(total, 10000);
}

// --- the tool as a process ------------------------------------------------

struct ProcessRun {
  int exit_code = -1;  // -1: killed by a signal or by the watchdog
  int signal = 0;
  bool hung = false;
  double seconds = 0;
  std::string out, err;
};

// Longer than any run here should take (the slowest are the time-limited
// ones at 2 s): past it the run is killed and counts as a hang.
constexpr double kWatchdogSeconds = 120;
// A run with --time-limit S must end by S plus this: the start and end of
// a process (loading the binary, freeing a large model), which the limit,
// counted from main(), does not see; generous for a loaded machine and the
// sanitized build.
constexpr double kProcessOverheadSeconds = 1.0;

ProcessRun run_ppcm(const std::vector<std::string>& args) {
  int out_pipe[2], err_pipe[2];
  if (pipe(out_pipe) != 0 || pipe(err_pipe) != 0) throw std::runtime_error("pipe failed");
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int null_in = open("/dev/null", O_RDONLY);  // `--guess -` reads an empty stdin
    dup2(null_in, 0);
    dup2(out_pipe[1], 1);
    dup2(err_pipe[1], 2);
    close(out_pipe[0]);
    close(err_pipe[0]);
    std::vector<char*> argv{const_cast<char*>(PPCM_BINARY)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(PPCM_BINARY, argv.data());
    _exit(127);
  }
  close(out_pipe[1]);
  close(err_pipe[1]);
  ProcessRun r;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&r.out, &r.err};
  int open_fds = 2;
  while (open_fds > 0) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > kWatchdogSeconds) {
      kill(pid, SIGKILL);
      r.hung = true;
      break;
    }
    if (poll(fds, 2, 200) <= 0) continue;
    for (int k = 0; k < 2; ++k) {
      if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP))) continue;
      char buf[4096];
      const ssize_t n = read(fds[k].fd, buf, sizeof buf);
      if (n > 0) {
        sinks[k]->append(buf, static_cast<std::size_t>(n));
      } else {
        close(fds[k].fd);
        fds[k].fd = -1;
        --open_fds;
      }
    }
  }
  for (const pollfd& f : fds)
    if (f.fd >= 0) close(f.fd);
  int status = 0;
  waitpid(pid, &status, 0);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  return r;
}

// Whether an answer is of strips cut into 1 or 2 segments (a `segments`
// key anywhere in it): they have no admissible motion, and no margin.
bool of_rigid_strips(const json& j) {
  if (j.is_object()) {
    for (const auto& item : j.items())
      if ((item.key() == "segments" && item.value().is_number() && item.value().get<double>() <= 2) ||
          of_rigid_strips(item.value()))
        return true;
  } else if (j.is_array()) {
    for (const auto& v : j)
      if (of_rigid_strips(v)) return true;
  }
  return false;
}

// A value that must be a number in a converged answer is null: nlohmann
// writes NaN and infinity as null. `stiffness` is null where C is singular,
// `stability_margin` where the strips have no admissible motion (`rigid`:
// 1 or 2 segments, README: the margin of a rigid structure).
bool has_null(const json& j, std::string* where, bool rigid, const std::string& at = "") {
  if (j.is_null()) {
    *where = at;
    return true;
  }
  if (j.is_object()) {
    for (const auto& item : j.items())
      if (item.key() != "stiffness" && !(rigid && item.key() == "stability_margin") &&
          has_null(item.value(), where, rigid, at + "/" + item.key()))
        return true;
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i)
      if (has_null(j[i], where, rigid, at + "/" + std::to_string(i))) return true;
  }
  return false;
}

std::string join(const std::vector<std::string>& args) {
  std::string s = "ppcm";
  for (const std::string& a : args) s += " '" + a + "'";
  return s;
}

// Exit counts and the contract of one run; empty when it holds.
struct RunStats {
  std::map<int, int> by_exit;
  int runs = 0, json_answers = 0, converged = 0;
  double longest_time_limited = 0;  // [s] the longest run with a --time-limit, for the log
  double its_time_limit = 0;        // [s] that run's --time-limit
  int time_limited = 0, ended_at_limit = 0;  // runs with a --time-limit; of them, answered time_limit
  int past_limit = 0;                        // and ran past it

  std::string check(const std::vector<std::string>& args, const ProcessRun& r) {
    ++runs;
    ++by_exit[r.exit_code];
    if (r.hung) return "did not end within " + std::to_string(kWatchdogSeconds) + " s";
    if (r.signal) return "killed by signal " + std::to_string(r.signal) + "\nstderr: " + r.err;
    if (r.exit_code < 0 || r.exit_code > 2) return "exit " + std::to_string(r.exit_code) + "\nstderr: " + r.err;
    if (r.exit_code == 2) {
      if (std::count(r.err.begin(), r.err.end(), '\n') != 1 || r.err.back() != '\n')
        return "exit 2 without exactly one line on stderr: '" + r.err + "'";
      if (!r.out.empty()) return "exit 2 with output on stdout: " + r.out.substr(0, 200);
      return "";
    }
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i] != "--time-limit") continue;
      const double limit = std::strtod(args[i + 1].c_str(), nullptr);
      ++time_limited;
      ended_at_limit += r.out.find("time_limit") != std::string::npos;
      if (r.seconds > longest_time_limited) {
        longest_time_limited = r.seconds;
        its_time_limit = limit;
      }
      if (r.seconds > limit + kProcessOverheadSeconds && ++past_limit)
        return "ran " + std::to_string(r.seconds) + " s, past its --time-limit of " + args[i + 1] + " s";
    }
    const auto has = [&](const char* a) { return std::find(args.begin(), args.end(), a) != args.end(); };
    if (!has("--json") || has("-h") || has("--help")) return "";  // help is text
    json j;
    try {
      j = json::parse(r.out);  // throws on anything after the one value
    } catch (const json::exception& e) {
      return std::string("--json output is not one JSON value: ") + e.what() + "\nstdout: " + r.out.substr(0, 300);
    }
    if (args[0] == "model") return j.is_object() ? "" : "`model` printed no JSON object";
    if (!j.is_object() || !j.contains("status") || !j["status"].is_string())
      return "--json output is not an object with a status: " + r.out.substr(0, 300);
    ++json_answers;
    if (j["status"] == "converged") {
      ++converged;
      std::string where;
      if (has_null(j, &where, of_rigid_strips(j))) return "converged answer with null (NaN or infinity) at " + where;
    }
    return "";
  }

  void print(const std::string& what) const {
    std::cout << "[fuzz] " << what << ", seed " << seed() << ": " << runs << " runs;";
    for (const auto& [code, n] : by_exit) std::cout << " exit " << code << ": " << n << ";";
    std::cout << " " << json_answers << " JSON answers, " << converged << " converged; " << time_limited
              << " runs with a --time-limit, " << ended_at_limit << " of them ended by it, " << past_limit << " past it; the longest "
              << "took " << longest_time_limited << " s (limit " << its_time_limit << " s)\n";
  }
};

std::string csv(const std::vector<double>& v) {
  std::string s;
  for (double x : v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", x);
    s += (s.empty() ? "" : ",") + std::string(buf);
  }
  return s;
}

// A command line that the tool should answer cheaply: few segments, and a
// --time-limit where the subcommand takes one.
std::vector<std::string> valid_command(Random& rng) {
  // 1 to 8 segments: cheap, and 1 and 2 are the rigid case (FuzzFindings).
  const std::string n = std::to_string(1 + rng.below(8));
  auto inputs = [&] {
    return csv({rng.uniform(-0.09, -0.02), rng.uniform(-0.5, 0.5), rng.uniform(-0.03, 0.03), rng.uniform(-0.5, 0.5),
                rng.uniform(0.02, 0.09), rng.uniform(-0.5, 0.5)});
  };
  auto load = [&] { return csv({rng.uniform(-2, 2), rng.uniform(-6, 2), rng.uniform(-0.1, 0.1)}); };
  // Short limits end solves early (status time_limit), the long one lets most finish.
  auto time_limit = [&] { return rng.pick(std::vector<std::string>{"0.05", "0.3", "2"}); };
  std::vector<std::string> a;
  switch (rng.below(6)) {
    case 0:
      a = {"forward", "--inputs", inputs(), "--load", load(), "--segments", n};
      if (rng.chance(0.3)) a.insert(a.end(), {"--solver", rng.pick(std::vector<std::string>{"newton-dense", "ceres", "ipopt", "nlopt"})});
      if (rng.chance(0.2)) a.insert(a.end(), {"--guess-pose", csv({rng.uniform(-0.02, 0.02), rng.uniform(0.22, 0.25), rng.uniform(-0.1, 0.1)})});
      if (rng.chance(0.1)) a.insert(a.end(), {"--bending", rng.pick(std::vector<std::string>{"1,1,1", "-1,1,-1", "1,-1,1"})});
      if (rng.chance(0.3)) a.insert(a.end(), {"--time-limit", time_limit()});
      break;
    case 1:
      a = {"inverse", "--pose", csv({rng.uniform(-0.03, 0.03), rng.uniform(0.2, 0.26), rng.uniform(-0.2, 0.2)}),
           "--segments", n, "--solver", rng.pick(std::vector<std::string>{"newton", "newton", "ipopt", "nlopt", "ceres"})};
      if (rng.chance(0.3)) a.insert(a.end(), {"--objective", "max-stiffness", "--direction", "1,0,0"});
      if (rng.chance(0.5)) a.insert(a.end(), {"--time-limit", time_limit()});
      break;
    case 2:
      a = {"modes", "--inputs", inputs(), "--load", load(), "--segments", n, "--time-limit", time_limit()};
      break;
    case 3:
      a = {"path", "--inputs", inputs(), "--to-load", load(), "--segments", n, "--time-limit", time_limit()};
      if (rng.chance(0.3)) a.insert(a.end(), {"--to-inputs", inputs(), "--steps", std::to_string(1 + rng.below(60))});
      break;
    case 4:
      a = {"stiffness-range", "--pose", csv({rng.uniform(-0.03, 0.03), rng.uniform(0.2, 0.26), rng.uniform(-0.2, 0.2)}),
           "--segments", n, "--time-limit", time_limit()};
      break;
    default:
      a = {"model"};
  }
  if (rng.chance(0.3)) a.push_back("--axial-compliance");
  if (rng.chance(0.7)) a.push_back("--json");
  return a;
}

// Printable values only: a control character inside a value is echoed
// into the one-line message as is (see the report of issue 13).
const std::vector<std::string> kMalformedNumbers = {
    "", "abc", "1e999", "-1e999", "nan", "inf", "-inf", "1.2.3", "1e", "--1", "0x1p3", " 1", "1 ", "+", ".", "-",
    "1d0", "1e-400", "\xe2\x88\x9e", "1,2", ",", "0,0,0,0,0,0,0", "99999999999999999999999"};
const std::vector<std::string> kBadSegments = {"0", "-1", "5001", "99999999999", "2.5", "1e3", "abc", "", "+3", " 4", "0x10"};
const std::vector<std::string> kStrayArguments = {"--bogus", "-z", "--", "-", "--json=yes", "--segments", "--inputs",
                                                  "extra", "--time-limit", "--pose", "--to-load", "--help-me", "--model"};

std::string damage_vector(const std::string& text, Random& rng) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (std::size_t comma; (comma = text.find(',', start)) != std::string::npos; start = comma + 1)
    parts.push_back(text.substr(start, comma - start));
  parts.push_back(text.substr(start));
  switch (rng.below(3)) {
    case 0:
      parts[rng.below(parts.size())] = rng.pick(kMalformedNumbers);
      break;
    case 1:
      if (parts.size() > 1) parts.pop_back();
      else parts.push_back("0");
      break;
    default:
      parts.push_back(rng.chance(0.5) ? "0" : "1e-3");
  }
  std::string s;
  for (std::size_t i = 0; i < parts.size(); ++i) s += (i ? "," : "") + parts[i];
  return s;
}

// One of the argument mutations, applied to a valid command.
std::vector<std::string> damaged_command(std::vector<std::string> a, Random& rng) {
  std::vector<std::size_t> values;  // indices of option values
  for (std::size_t i = 1; i + 1 < a.size(); ++i)
    if (a[i].rfind("--", 0) == 0 && a[i + 1].rfind("--", 0) != 0) values.push_back(i + 1);
  switch (rng.below(6)) {
    case 0:  // a malformed number or a wrong count in one value
      if (!values.empty()) {
        const std::size_t v = rng.pick(values);
        a[v] = a[v - 1] == "--segments" ? rng.pick(kBadSegments) : damage_vector(a[v], rng);
        break;
      }
      [[fallthrough]];
    case 1:  // out-of-range segments
      a.insert(a.end(), {"--segments", rng.pick(kBadSegments)});
      break;
    case 2:  // a stray argument anywhere after the subcommand
      a.insert(a.begin() + static_cast<long>(1 + rng.below(a.size())), rng.pick(kStrayArguments));
      break;
    case 3:  // an option dropped (maybe a required one, or its value)
      if (a.size() > 1) a.erase(a.begin() + static_cast<long>(1 + rng.below(a.size() - 1)));
      break;
    case 4:  // an option repeated
      if (!values.empty()) {
        const std::size_t v = rng.pick(values);
        a.insert(a.end(), {a[v - 1], a[v]});
      }
      break;
    default:  // another subcommand's or an unknown subcommand
      a[0] = rng.pick(std::vector<std::string>{"forwards", "", "inverse", "modes", "path", "model", "batch", "-h"});
  }
  return a;
}

TEST(FuzzCommandLine, EveryRunKeepsTheExitAndOutputContract) {
  Random rng(seed() + 1);
  Failures failures;
  RunStats stats;
  constexpr int kValid = 120, kDamaged = 240, kModelFiles = 80;
  const std::string model_path = temp_path("cli_model.json");
  for (int c = 0; c < kValid + kDamaged + kModelFiles; ++c) {
    std::vector<std::string> args = valid_command(rng);
    if (c >= kValid + kDamaged) {
      // A mutated model file (accepted or refused by the parser), with few
      // segments so that an accepted one stays cheap to solve.
      // Mostly one extreme value, which the parser often accepts, so that
      // such models reach the solvers.
      std::string what;
      Mutation first = kDeleteKey;
      json j = rng.pick(model_templates());
      if (rng.chance(0.6)) what = mutate(j, kExtremeValue, rng);
      else j = mutated_model(rng, &what, &first);
      write_text(model_path, rng.chance(0.2) ? damage_text(j.dump(2), rng, &what) : j.dump(2));
      if (args[0] == "model") args = {"forward", "--inputs", "-0.06,0.3,0,0.1,0.05,-0.2", "--segments", "4", "--json"};
      args.insert(args.end(), {"--model", model_path});
    } else if (c >= kValid) {
      args = damaged_command(args, rng);
    }
    const ProcessRun r = run_ppcm(args);
    const std::string problem = stats.check(args, r);
    if (!problem.empty()) failures.add("CLI case " + std::to_string(c) + ": " + join(args) + "\n" + problem);
  }
  std::remove(model_path.c_str());
  stats.print("command lines (" + std::to_string(kValid) + " valid, " + std::to_string(kDamaged) + " damaged, " +
              std::to_string(kModelFiles) + " with mutated model files)");
  RecordProperty("seed", std::to_string(seed()));
  RecordProperty("runs", stats.runs);
  EXPECT_EQ(failures.count, 0);
  // The valid commands must mostly be answered: a fuzz run that only ever
  // met refusals would check nothing of the answers.
  EXPECT_GT(stats.converged, kValid / 4);
}

TEST(FuzzCommandLine, GuessFilesAreReadOrRefused) {
  // A forward answer, mutated as the model files are, given back with --guess.
  const std::vector<std::string> base = {"forward", "--inputs", "-0.06,0.3,0,0.1,0.05,-0.2", "--segments", "4", "--json"};
  const ProcessRun original = run_ppcm(base);
  ASSERT_EQ(original.exit_code, 0) << original.err;
  const json answer = json::parse(original.out);
  Random rng(seed() + 2);
  Failures failures;
  RunStats stats;
  constexpr int kCases = 120;
  const std::string path = temp_path("guess.json");
  for (int c = 0; c < kCases; ++c) {
    json j = answer;
    std::string what;
    for (int i = 0, n = 1 + static_cast<int>(rng.below(2)); i < n; ++i)
      what += (i ? "; " : "") + mutate(j, static_cast<Mutation>(rng.below(kNotAnObject)), rng);
    write_text(path, rng.chance(0.2) ? damage_text(j.dump(), rng, &what) : j.dump());
    std::vector<std::string> args = base;
    args.insert(args.end(), {"--guess", path});
    const ProcessRun r = run_ppcm(args);
    const std::string problem = stats.check(args, r);
    if (!problem.empty()) failures.add("guess case " + std::to_string(c) + " (" + what + "): " + problem);
  }
  std::remove(path.c_str());
  stats.print("--guess files");
  RecordProperty("runs", stats.runs);
  EXPECT_EQ(failures.count, 0);
}

TEST(FuzzModelFiles, StripsWhoseStiffnessOverflowsOrVanishesAreRefused) {
  // Found by this fuzz: finite values whose E w t^3 / 12 is inf or 0 were
  // accepted, and the solvers then met a non-finite residual.
  for (const auto& [key, value] : std::vector<std::pair<std::string, double>>{
           {"thickness", 1e154}, {"width", 1e308}, {"youngs_modulus", 5e-324}, {"thickness", 1e-120}}) {
    json j = model_templates()[0];
    j["links"][key] = value;
    try {
      ppcm::model_from_json(j);
      ADD_FAILURE() << key << " = " << value << " was accepted";
    } catch (const ppcm::ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("links: the "), std::string::npos) << e.what();
    }
  }
}

// Findings of this fuzz, each kept as a test of its fix.

// guess_file.cpp takes limbs[j].points.back() without checking that the
// array is not empty: a segmentation fault (exit 139).
TEST(FuzzFindings, AGuessFileWithAnEmptyPointsListIsRefused) {
  const std::vector<std::string> base = {"forward", "--inputs", "-0.06,0.3,0,0.1,0.05,-0.2", "--segments", "4", "--json"};
  const ProcessRun original = run_ppcm(base);
  ASSERT_EQ(original.exit_code, 0) << original.err;
  json j = json::parse(original.out);
  j["limbs"][1]["points"] = json::array();
  const std::string path = temp_path("empty_points.json");
  write_text(path, j.dump());
  std::vector<std::string> args = base;
  args.insert(args.end(), {"--guess", path});
  const ProcessRun r = run_ppcm(args);
  std::remove(path.c_str());
  RunStats stats;
  EXPECT_EQ(stats.check(args, r), "");
  EXPECT_EQ(r.exit_code, 2);
}

// With 1 or 2 segments the strips have no joint motion left once their tips
// follow the platform (3n + 3 unknowns, 9 closure conditions): the
// equilibrium is rigid, stable without a margin to report, and the JSON
// says so with a null margin (README). The fuzz first met this as a
// "null in a converged answer".
TEST(FuzzFindings, ATwoSegmentAnswerIsStableWithoutAMargin) {
  const std::vector<std::string> args = {"forward", "--inputs", "-0.05513,-0.4507,-0.002944,0.03696,0.0429,-0.4687",
                                         "--load", "-0.5755,-4.605,0.07504", "--segments", "2", "--json"};
  const ProcessRun r = run_ppcm(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  RunStats stats;
  EXPECT_EQ(stats.check(args, r), "");
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_TRUE(j["stability_margin"].is_null());
  // Three segments leave 3 admissible motions: a margin again.
  std::vector<std::string> three = args;
  three[6] = "3";
  const ProcessRun r3 = run_ppcm(three);
  ASSERT_EQ(r3.exit_code, 0) << r3.err;
  EXPECT_TRUE(json::parse(r3.out)["stability_margin"].is_number());
}

// A control character in a value is echoed into the message as it is: a
// newline makes the one line two.
TEST(FuzzFindings, ANewlineInAValueKeepsTheMessageOnOneLine) {
  const std::vector<std::string> args = {"forward", "--inputs", "-0.06,0.3\n0,0.1,0.05,-0.2"};
  const ProcessRun r = run_ppcm(args);
  RunStats stats;
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(stats.check(args, r), "");
}

}  // namespace
