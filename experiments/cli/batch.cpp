#include "batch.hpp"

#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "arguments.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm::cli {

namespace {

using ojson = nlohmann::ordered_json;

// Warm answers are checked against the cold answer at least every this many
// lines (--warm verified), and held until then.
constexpr size_t kSettleEvery = 4;
// After a check that fails, this many lines are solved cold only: where the
// cold answer jumps between coexisting stable equilibria from one line to
// the next (it can: the first of the continuation's bow patterns that ends
// stable wins), a warm start cannot follow it.
constexpr int kColdAfterMismatch = 64;

enum class WarmMode { kVerified, kFollow, kOff };

struct Settings {
  std::string command;
  std::string solver;  // the batch's --solver ("" for inverse: the command's default)
  std::optional<std::string> time_limit;
  WarmMode warm = WarmMode::kVerified;
  bool csv = false;
  int shard = 0, shards = 1;
};

// ---- one question: a line's keys are its command's flags ----

// Keys that belong to the whole batch, not to one question.
bool batch_level(const std::string& key) {
  for (const char* k : {"model", "segments", "axial-compliance", "solver", "json", "input", "jobs", "shard", "csv", "warm"})
    if (key == k) return true;
  return false;
}

// A JSON value as the text of its flag, as the CLI would be given it:
// numbers exactly (shortest round trip), arrays comma-joined (nested arrays,
// the rows of a stiffness, flattened), strings as they are.
std::string flag_text(const std::string& key, const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number() || v.is_boolean()) return v.dump();
  if (v.is_array()) {
    std::string out;
    for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + flag_text(key, v[i]);
    return out;
  }
  throw UsageError("'" + key + "': " + (v.is_object() ? "an object" : "null inside an array") +
                   " is not a value (give a number, a string or an array)");
}

struct Question {
  long line = 0;
  std::string bad;  // not empty: bad input, the message the CLI would print
  ForwardArgs forward;
  InverseArgs inverse;
  ModesArgs modes;
  bool own_start = false;  // forward: the line names its start (guess-pose, guess, bending)
};

Question parse_question(const Settings& s, long line, const std::string& text) {
  Question q;
  q.line = line;
  try {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw UsageError(std::string("the line is not JSON (") + e.what() + ")");
    }
    if (!j.is_object())
      throw UsageError("a question is a JSON object of the " + s.command + " flags without the dashes, e.g. " +
                       (s.command == "inverse" ? "{\"pose\": [0, 0.24, 0]}" : "{\"inputs\": [-0.06, 0.3, 0, 0.1, 0.05, -0.2]}"));
    // The command's own options parse the line (their names, checks and
    // messages); only `forward` registers its --inputs and --load in main.cpp.
    CLI::App app{"a question of ppcm batch " + s.command};
    if (s.command == "forward") {
      app.add_option("--inputs", q.forward.inputs)->required();
      app.add_option("--load", q.forward.load);
      add_start_options(&app, q.forward.start);
      add_time_limit_option(&app, q.forward.time_limit);
    } else if (s.command == "inverse") {
      add_inverse_options(&app, q.inverse);
    } else {
      add_modes_options(&app, q.modes);
    }
    std::vector<std::string> args;
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& key = it.key();
      if (batch_level(key))
        throw UsageError("'" + key + "' is an option of the whole batch: give --" + key +
                         " once on the batch command line");
      if (key == "help" || key.empty() || key[0] == '-' || !app.get_option_no_throw("--" + key)) {
        std::string keys;
        for (const CLI::Option* o : app.get_options()) {
          const std::string name = o->get_name();
          if (name == "--help" || name == "--solver") continue;
          keys += (keys.empty() ? "" : ", ") + name.substr(2);
        }
        throw UsageError("unknown key '" + key + "' (a " + s.command + " question takes " + keys + ")");
      }
      if (it->is_null()) continue;  // as if the flag were not given
      args.push_back("--" + key + "=" + flag_text(key, *it));
    }
    std::reverse(args.begin(), args.end());  // CLI11 takes them last first
    app.parse(args);
    if (s.command == "forward") {
      if (q.forward.start.guess_file && *q.forward.start.guess_file == "-")
        throw UsageError("--guess -: stdin holds the batch's questions; give the guess as a file");
      q.forward.start.solver = s.solver;
      if (!q.forward.time_limit) q.forward.time_limit = s.time_limit;
      q.own_start = q.forward.start.guess_pose || q.forward.start.guess_file || q.forward.start.bending;
    } else if (s.command == "inverse") {
      q.inverse.solver = s.solver;
      if (!q.inverse.time_limit) q.inverse.time_limit = s.time_limit;
    } else {
      q.modes.solver = s.solver;
      if (!q.modes.time_limit) q.modes.time_limit = s.time_limit;
    }
  } catch (const CLI::ParseError& e) {
    q.bad = e.what();
  } catch (const UsageError& e) {
    q.bad = e.what();
  }
  return q;
}

// ---- answers ----

struct Answer {
  std::string json;  // the command's --json object (or bad_input, internal_error), one line
  int status = 2;    // the single command's exit status
  bool warm_key = false;  // forward and inverse say whether they were warm-started
  bool warm = false;
  // What the next line may start from, and what a warm answer is checked by:
  std::string mode;       // the working mode: limb order and bending
  Eigen::VectorXd state;  // forward: the equilibrium state; inverse: the inputs
  Eigen::VectorXd where;  // forward: inputs and load; inverse: pose and load
  std::string kind;       // inverse: objective and search (a warm start stays within one)
  bool ok() const { return status == 0; }
};

std::string mode_of(const ForwardResult& r) {
  if (!r.has_equilibrium()) return "";
  std::string m = limb_order(r.inputs);
  for (int b : r.shape->bending) m += b > 0 ? " +1" : b < 0 ? " -1" : " 0";
  return m;
}

ojson status_object(const char* status, const std::string& message) {
  ojson j;
  j["status"] = status;
  j["message"] = message;
  return j;
}

// Answers one question after another, the next from the previous (one per
// thread: its own manipulator and backends).
class Answerer {
 public:
  Answerer(const Model& model, const Settings& s) : model_(model), s_(s), manipulator_(make_manipulator(model)) {
    length_ = manipulator_->characteristic_length;
    double ei = 0.0;
    for (const auto& strip : model.strips) ei += strip.bending_stiffness() / kNumLimbs;
    force_ = 0.1 * ei / (length_ * length_);
    moment_ = 0.1 * ei / length_;
  }

  // The answer to q: from `from` (the previous line's) when that is close
  // and the warm solve lands in its working mode; otherwise the command's
  // own (cold) solve. `from` null: cold.
  Answer answer(const Question& q, const Answer* from) const {
    Answer out;
    if (!q.bad.empty()) {
      out.json = status_object("bad_input", q.bad).dump();
      return out;
    }
    CommonOptions common;  // the model is loaded; the answer is the --json object
    common.json = true;
    std::ostringstream os;
    try {
      if (s_.command == "forward") {
        out.warm_key = true;
        ForwardArgs a = q.forward;
        a.solve = [&](const Inputs& u, const Wrench& load, const Deadline& deadline,
                      const std::function<ForwardResult()>& cold) {
          out.where.resize(9);
          out.where << u, load;
          ForwardResult r;
          if (from && from->ok() && !q.own_start && close(from->where, out.where, /*pose=*/false)) {
            ForwardSolveOptions opt;
            opt.solver = a.start.solver;
            opt.deadline = deadline;
            opt.guess_state = from->state;
            r = solve_forward(manipulator_, u, load, opt);
            out.warm = r.report.converged() && mode_of(r) == from->mode;
          }
          if (!out.warm) r = cold();
          out.mode = mode_of(r);
          out.state = r.state;
          return r;
        };
        out.status = run_forward(model_, common, a, os);
      } else if (s_.command == "inverse") {
        out.warm_key = true;
        InverseArgs a = q.inverse;
        a.solve = [&](const Pose& pose, const Wrench& load, const InverseObjective& objective,
                      const InverseSolveOptions& options) {
          out.where.resize(6);
          out.where << pose, load;
          out.kind = objective.name() + "/" + std::to_string(static_cast<int>(options.search));
          // No sampling moved from another line's pose: each answer is the
          // one a process of its own gives.
          InverseSolveOptions cold = options;
          cold.global.use_cache = false;
          InverseResult r;
          if (from && from->ok() && from->kind == out.kind && close(from->where, out.where, /*pose=*/true)) {
            InverseSolveOptions warm = cold;
            warm.search = InverseSearch::kLocal;
            warm.start_inputs = Inputs(from->state);
            r = solve_inverse(model_, pose, load, objective, warm);
            out.warm = r.report.converged() && mode_of(r.equilibrium) == from->mode;
          }
          if (!out.warm) r = solve_inverse(model_, pose, load, objective, cold);
          out.mode = mode_of(r.equilibrium);
          out.state = r.inputs;
          return r;
        };
        out.status = run_inverse(model_, common, a, os);
      } else {
        out.status = run_modes(model_, common, q.modes, os);
      }
      out.json = os.str();
      while (!out.json.empty() && out.json.back() == '\n') out.json.pop_back();
    } catch (const UsageError& e) {  // what main turns into exit 2
      out = Answer{};
      out.json = status_object("bad_input", e.what()).dump();
    } catch (const ModelError& e) {
      out = Answer{};
      out.json = status_object("bad_input", std::string("invalid model: ") + e.what()).dump();
    } catch (const InputError& e) {
      out = Answer{};
      out.json = status_object("bad_input", e.what()).dump();
    } catch (const std::exception& e) {
      out = Answer{};
      out.status = 1;
      out.json = status_object("internal_error", e.what()).dump();
    }
    return out;
  }

  // The same answer within the solvers' tolerance: the same equilibrium
  // (joint angles to ModesOptions::duplicate_tolerance), the same inputs.
  bool same(const Answer& a, const Answer& b) const {
    if (a.mode != b.mode || a.state.size() != b.state.size()) return false;
    if (s_.command == "forward")
      return same_equilibrium(model_, a.state, b.state, ModesOptions{}.duplicate_tolerance);
    return (scaled_inputs(Inputs(a.state), length_) - scaled_inputs(Inputs(b.state), length_)).lpNorm<Eigen::Infinity>() <=
           kSameInputs;
  }

  // Inverse answers that agree to this in the input metric (q / L, psi) are
  // one optimum: the backends stop within ~1e-7 of it, distinct optima lie
  // 0.25 apart at least (GlobalSearchOptions::distinct).
  static constexpr double kSameInputs = 1e-5;

 private:
  // Close enough to start from: a tenth of a continuation step or less
  // (|dq| <= 0.02 L, |dpsi| <= 0.05 rad; |dx|, |dy| <= 0.02 L, |dphi| <= 0.05
  // rad for a pose; |dfx|, |dfy| <= 0.1 EI/L^2, |dmz| <= 0.1 EI/L).
  bool close(const Eigen::VectorXd& a, const Eigen::VectorXd& b, bool pose) const {
    if (a.size() != b.size()) return false;
    const Eigen::VectorXd d = (a - b).cwiseAbs();
    const int n = pose ? 3 : 6;
    for (int i = 0; i < n; ++i) {
      const bool length = pose ? i < 2 : i % 2 == 0;
      if (!(d(i) <= (length ? 0.02 * length_ : 0.05))) return false;
    }
    return d(n) <= force_ && d(n + 1) <= force_ && d(n + 2) <= moment_;
  }

  const Model& model_;
  const Settings& s_;
  std::shared_ptr<const Manipulator> manipulator_;
  double length_ = 1.0, force_ = 0.0, moment_ = 0.0;
};

// ---- the output: JSON Lines or CSV ----

struct Column {
  std::string name;
  std::string pointer;  // into the command's JSON object
};

std::vector<Column> csv_columns(const std::string& command) {
  std::vector<Column> c{{"line", ""}, {"status", "/status"}};
  auto add3 = [&](const std::string& at, const std::vector<std::string>& names) {
    for (size_t k = 0; k < names.size(); ++k) c.push_back({names[k], at + "/" + std::to_string(k)});
  };
  const std::vector<std::string> inputs{"q1", "psi1", "q2", "psi2", "q3", "psi3"};
  auto equilibrium = [&](const std::string& at) {
    add3(at + "/pose", {"pose_x", "pose_y", "pose_phi"});
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k)
        c.push_back({"k" + std::to_string(i + 1) + std::to_string(k + 1),
                     at + "/stiffness/" + std::to_string(i) + "/" + std::to_string(k)});
    for (const char* key : {"stable", "stability_margin", "energy", "limb_order"}) c.push_back({key, at + "/" + key});
    add3(at + "/bending", {"bending1", "bending2", "bending3"});
  };
  if (command == "forward") {
    c.push_back({"warm", ""});
    add3("/inputs", inputs);
    add3("/load", {"fx", "fy", "mz"});
    equilibrium("");
    for (const char* key : {"iterations", "residual_inf", "solve_time_s"}) c.push_back({key, std::string("/") + key});
  } else if (command == "inverse") {
    c.push_back({"warm", ""});
    c.push_back({"meets_request", "/meets_request"});
    c.push_back({"objective", "/objective/name"});
    c.push_back({"objective_value", "/objective/value"});
    add3("/inputs", inputs);
    add3("/load", {"fx", "fy", "mz"});
    add3("/pose_error", {"pose_error_x", "pose_error_y", "pose_error_phi"});
    equilibrium("");
    for (const char* key : {"inverse_iterations", "inverse_time_s"}) c.push_back({key, std::string("/") + key});
  } else {
    add3("/inputs", inputs);
    add3("/load", {"fx", "fy", "mz"});
    c.push_back({"modes", "/mode_count"});
    c.push_back({"stable_modes", "/stable_mode_count"});
    equilibrium("/modes/0");  // the stable one of least energy, when one is stable
    c.push_back({"time_s", "/time_s"});
  }
  c.push_back({"message", "/message"});
  return c;
}

std::string csv_cell(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string q = "\"";
  for (char ch : text) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

class Sink {
 public:
  Sink(std::ostream& os, const Settings& s) : os_(os), s_(s) {
    if (s.csv) columns_ = csv_columns(s.command);
  }

  void header() {
    if (!s_.csv) return;
    for (size_t i = 0; i < columns_.size(); ++i) os_ << (i ? "," : "") << columns_[i].name;
    os_ << "\n";
  }

  void emit(long line, const Answer& a) {
    if (!s_.csv) {
      os_ << "{\"line\":" << line;
      if (a.warm_key) os_ << ",\"warm\":" << (a.warm ? "true" : "false");
      os_ << (a.json.size() > 2 ? "," + a.json.substr(1) : std::string("}")) << "\n";
      return;
    }
    ojson j = ojson::parse(a.json);
    if (j.contains("modes") && j["modes"].is_array()) {
      int stable = 0;
      for (const auto& m : j["modes"]) stable += m.value("stable", false) ? 1 : 0;
      j["mode_count"] = j["modes"].size();
      j["stable_mode_count"] = stable;
    }
    for (size_t i = 0; i < columns_.size(); ++i) {
      const Column& c = columns_[i];
      std::string cell;
      if (c.name == "line") cell = std::to_string(line);
      else if (c.name == "warm") cell = a.warm_key ? (a.warm ? "true" : "false") : "";
      else cell = value(j, c.pointer);
      os_ << (i ? "," : "") << cell;
    }
    os_ << "\n";
  }

  void flush() { os_.flush(); }

 private:
  static std::string value(const ojson& j, const std::string& pointer) {
    try {
      const ojson::json_pointer p(pointer);
      if (!j.contains(p)) return "";
      const ojson& v = j.at(p);
      if (v.is_null()) return "";
      if (v.is_string()) return csv_cell(v.get<std::string>());
      return v.dump();
    } catch (const nlohmann::json::exception&) {
      return "";  // a key under a null (no equilibrium)
    }
  }

  std::ostream& os_;
  const Settings& s_;
  std::vector<Column> columns_;
};

// ---- the input ----

// Lines of a file descriptor: every physical line counts in the numbering
// ("line"); blank lines and those of other shards are skipped.
class LineReader {
 public:
  LineReader(int fd, const Settings& s) : fd_(fd), s_(s) {}

  // The next question's line; false at the end. Before it would wait for
  // input, it calls before_wait (to write what is ready: a pipe fed by a
  // loop that waits for each answer).
  bool next(long* index, std::string* text, const std::function<void()>& before_wait) {
    while (true) {
      const size_t nl = buf_.find('\n', pos_);
      if (nl == std::string::npos && !eof_) {
        if (before_wait && !readable()) before_wait();
        fill();
        continue;
      }
      if (nl == std::string::npos && pos_ >= buf_.size()) return false;
      std::string line = buf_.substr(pos_, nl == std::string::npos ? std::string::npos : nl - pos_);
      pos_ = nl == std::string::npos ? buf_.size() : nl + 1;
      if (pos_ > (1u << 20)) {
        buf_.erase(0, pos_);
        pos_ = 0;
      }
      const long i = count_++;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.find_first_not_of(" \t") == std::string::npos) continue;
      if (i % s_.shards != s_.shard) continue;
      *index = i;
      *text = std::move(line);
      return true;
    }
  }

 private:
  bool readable() const {
    pollfd p{fd_, POLLIN, 0};
    return poll(&p, 1, 0) > 0;
  }
  void fill() {
    char chunk[65536];
    while (true) {
      const ssize_t n = ::read(fd_, chunk, sizeof chunk);
      if (n > 0) {
        buf_.append(chunk, static_cast<size_t>(n));
        return;
      }
      if (n < 0 && errno == EINTR) continue;
      eof_ = true;  // the end, or a read error: the lines so far are the batch
      return;
    }
  }

  int fd_;
  const Settings& s_;
  std::string buf_;
  size_t pos_ = 0;
  bool eof_ = false;
  long count_ = 0;
};

using Lines = std::vector<std::pair<long, std::string>>;

// ---- progress on a terminal ----

class Progress {
 public:
  Progress(const std::atomic<long>& done, long total) : done_(done), total_(total) {
    if (!isatty(STDERR_FILENO)) return;
    thread_ = std::thread([this] {
      std::unique_lock<std::mutex> lock(mutex_);
      while (!stop_cv_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stopped_; })) print(false);
    });
  }
  ~Progress() { stop(); }

  void stop() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopped_ = true;
    }
    stop_cv_.notify_all();
    thread_.join();
    print(true);
  }

 private:
  void print(bool last) const {
    const long done = done_.load();
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const double rate = t > 0 ? done / t : 0.0;
    char text[160];
    if (total_ >= 0 && !last && rate > 0) {
      const double eta = (total_ - done) / rate;
      std::snprintf(text, sizeof text, "ppcm batch: %ld/%ld lines (%.1f %%), %.1f lines/s, ETA %d:%02d:%02d", done,
                    total_, total_ ? 100.0 * done / total_ : 100.0, rate, static_cast<int>(eta / 3600),
                    static_cast<int>(eta / 60) % 60, static_cast<int>(eta) % 60);
    } else {
      std::snprintf(text, sizeof text, "ppcm batch: %ld lines%s, %.1f lines/s, %.1f s", done, last ? " done" : "",
                    rate, t);
    }
    std::fprintf(stderr, "\r%-79s%s", text, last ? "\n" : "");
    std::fflush(stderr);
  }

  const std::atomic<long>& done_;
  const long total_;
  const std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  std::mutex mutex_;
  std::condition_variable stop_cv_;
  bool stopped_ = false;
  std::thread thread_;
};

// ---- the lines of one block, in order ----

// Warm answers are held until settled: with --warm verified, the last one
// is solved cold too; the same equilibrium (inputs) there and the held
// answers stand (the checked line gets the cold answer), else every held
// line is solved cold, and so are the next kColdAfterMismatch lines.
// Settled every kSettleEvery lines, where a line is not warm (no start, a
// failed or mode-changing warm solve, a bad line), before the input would be
// waited for, and at the end.
void answer_lines(const Answerer& answerer, const Settings& s, const std::function<bool(long*, std::string*, const std::function<void()>&)>& next,
                  Sink& sink, std::atomic<long>& done, std::atomic<bool>& failed) {
  struct Held {
    Question q;
    Answer a;
  };
  std::optional<Answer> prev;
  std::vector<Held> held;
  int cold_left = 0;
  const auto emit = [&](long line, const Answer& a) {
    sink.emit(line, a);
    if (!a.ok()) failed = true;
    ++done;
  };
  const auto settle = [&] {
    if (held.empty()) return;
    if (s.warm == WarmMode::kVerified) {
      Answer check = answerer.answer(held.back().q, nullptr);
      if (!(check.ok() && answerer.same(check, held.back().a))) {
        for (size_t i = 0; i + 1 < held.size(); ++i) held[i].a = answerer.answer(held[i].q, nullptr);
        cold_left = kColdAfterMismatch;
      }
      held.back().a = std::move(check);
      prev.reset();
      if (held.back().a.ok()) prev = held.back().a;
    }
    for (const Held& h : held) emit(h.q.line, h.a);
    held.clear();
  };
  long index = 0;
  std::string text;
  while (next(&index, &text, [&] {
    settle();
    sink.flush();
  })) {
    Question q = parse_question(s, index, text);
    const bool may_warm = s.warm != WarmMode::kOff && prev && cold_left == 0;
    if (cold_left > 0) --cold_left;
    Answer a = answerer.answer(q, may_warm ? &*prev : nullptr);
    if (a.warm) {
      prev = a;
      held.push_back({std::move(q), std::move(a)});
      if (held.size() >= kSettleEvery) settle();
      continue;
    }
    settle();
    prev.reset();
    if (a.ok()) prev = a;
    emit(q.line, a);
  }
  settle();
  sink.flush();
}


}  // namespace

BatchCommand add_batch_command(CLI::App& app, CommonOptions& common) {
  BatchCommand b;
  b.args = std::make_shared<BatchArgs>();
  BatchArgs& a = *b.args;
  CLI::App* cmd = app.add_subcommand(
      "batch", "many questions through one process: JSON Lines in (one object of the command's flags per line), JSON Lines or CSV out");
  cmd->add_option("command", a.command, "forward|inverse|modes")->required()->check(CLI::IsMember({"forward", "inverse", "modes"}));
  cmd->add_option("--model", common.model_file, "model JSON file (default: the embedded model)");
  cmd->add_option("--segments", common.segments, "segments per strip, 1 to 5000");
  cmd->add_flag("--axial-compliance", common.axial_compliance, "add the strips' axial compliance");
  cmd->add_option("--input", a.input, "FILE of questions, one JSON object per line (default -: stdin)")->capture_default_str();
  cmd->add_option("--solver", a.solver,
                  "backend of every line (default: the command's): forward, modes: " + choices(forward_backend_names()) +
                      "; inverse: " + choices(inverse_backend_names()));
  add_time_limit_option(cmd, a.time_limit);
  cmd->add_option("--jobs", a.jobs, "J threads, each a contiguous block of the lines (default 1; 1 with ipopt)");
  cmd->add_option("--shard", a.shard, "i/N: only the lines whose index % N == i (merge the parts by \"line\")");
  cmd->add_option("--warm", a.warm,
                  "verified: each line from the previous answer when close, checked against a cold solve every " +
                      std::to_string(kSettleEvery) +
                      " lines (the single command's answers, but where two stable equilibria coexist and its "
                      "pick switches for a line or two); follow: unchecked (a sweep stays on its branch); off: "
                      "every line cold (exactly the single command's answers, whatever the shards and jobs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"verified", "follow", "off"}));
  cmd->add_flag("--csv", a.csv, "CSV with a header instead of JSON Lines (the numbers of each answer)");
  b.cmd = cmd;
  return b;
}

int run_batch(const Model& model, const CommonOptions&, const BatchCommand& batch, std::ostream& out) {
  const BatchArgs& b = *batch.args;
  Settings s;
  s.command = b.command;
  s.csv = b.csv;
  s.warm = b.warm == "off" ? WarmMode::kOff : b.warm == "follow" ? WarmMode::kFollow : WarmMode::kVerified;
  s.time_limit = b.time_limit;
  parse_time_limit(b.time_limit);  // a bad one is refused once, here
  // The backend of every line, and whether threads may share it.
  bool thread_safe = true;
  std::string backend_name;
  try {
    if (s.command == "inverse") {
      s.solver = b.solver.value_or("");
      backend_name = s.solver.empty() ? default_inverse_backend() : s.solver;
      thread_safe = inverse_backend(backend_name).thread_safe;
    } else {
      s.solver = b.solver.value_or("newton");
      backend_name = s.solver;
      thread_safe = forward_backend(backend_name).thread_safe;
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--solver: ") + e.what());
  }
  int jobs = b.jobs ? parse_int("--jobs", *b.jobs, 1, 256) : 1;
  if (b.shard) std::tie(s.shard, s.shards) = parse_shard(*b.shard);
  if (jobs > 1 && !thread_safe) {
    std::cerr << "ppcm: note: --jobs " << jobs << " ignored: the solver " << backend_name
              << " is not thread-safe (Ipopt's MUMPS); the lines run on one thread\n";
    jobs = 1;
  }
  int fd = STDIN_FILENO;
  if (b.input != "-") {
    fd = ::open(b.input.c_str(), O_RDONLY | O_CLOEXEC);
    struct stat st {};
    if (fd < 0 || fstat(fd, &st) != 0 || S_ISDIR(st.st_mode)) {
      if (fd >= 0) ::close(fd);
      throw UsageError("--input " + b.input + ": cannot be read");
    }
  }
  struct CloseFd {
    int fd;
    ~CloseFd() {
      if (fd != STDIN_FILENO) ::close(fd);
    }
  } close_fd{fd};
  LineReader reader(fd, s);
  struct stat st {};
  // A pipe read by one thread is answered as it comes; otherwise the lines
  // are read first (the blocks need their number, the progress its total).
  const bool stream = jobs == 1 && fstat(fd, &st) == 0 && !S_ISREG(st.st_mode);

  Sink head(out, s);
  head.header();
  std::atomic<long> done{0};
  std::atomic<bool> failed{false};
  if (stream) {
    Progress progress(done, -1);
    const Answerer answerer(model, s);
    answer_lines(answerer, s, [&](long* i, std::string* t, const std::function<void()>& wait) { return reader.next(i, t, wait); },
                 head, done, failed);
    progress.stop();
    return failed ? 1 : 0;
  }
  Lines lines;
  {
    long i;
    std::string t;
    while (reader.next(&i, &t, nullptr)) lines.emplace_back(i, std::move(t));
  }
  const size_t n = lines.size();
  jobs = static_cast<int>(std::max<size_t>(1, std::min<size_t>(jobs, n)));
  Progress progress(done, static_cast<long>(n));
  // Block k: lines [k n / J, (k + 1) n / J). Block 0 writes to `out` as it
  // goes; the others to files of their own, appended in order when done.
  struct Block {
    size_t begin, end;
    std::string path;
    std::unique_ptr<std::ofstream> file;
    std::thread thread;
    std::string error;
  };
  std::vector<Block> blocks(jobs);
  for (int k = 0; k < jobs; ++k) {
    blocks[k].begin = n * k / jobs;
    blocks[k].end = n * (k + 1) / jobs;
    if (k == 0) continue;
    const char* dir = std::getenv("TMPDIR");
    std::string templ = std::string(dir && *dir ? dir : "/tmp") + "/ppcm-batch-XXXXXX";
    const int tfd = mkstemp(templ.data());
    if (tfd < 0) throw UsageError("--jobs " + std::to_string(jobs) + ": no temporary file in " + templ);
    ::close(tfd);
    blocks[k].path = templ;
    blocks[k].file = std::make_unique<std::ofstream>(templ, std::ios::binary | std::ios::trunc);
  }
  for (int k = 0; k < jobs; ++k) {
    Block& blk = blocks[k];
    blk.thread = std::thread([&, k] {
      Block& me = blocks[k];
      try {
        std::ostream& os = k == 0 ? out : *me.file;
        Sink sink(os, s);
        const Answerer answerer(model, s);
        size_t at = me.begin;
        answer_lines(
            answerer, s,
            [&](long* i, std::string* t, const std::function<void()>&) {
              if (at >= me.end) return false;
              *i = lines[at].first;
              *t = lines[at].second;
              ++at;
              return true;
            },
            sink, done, failed);
      } catch (const std::exception& e) {
        me.error = e.what();
        failed = true;
      }
    });
    (void)blk;
  }
  std::string error;
  for (int k = 0; k < jobs; ++k) {
    blocks[k].thread.join();
    if (!blocks[k].error.empty() && error.empty()) error = blocks[k].error;
    if (k == 0) continue;
    blocks[k].file->close();
    {
      std::ifstream in(blocks[k].path, std::ios::binary);
      if (in.peek() != std::char_traits<char>::eof()) out << in.rdbuf();  // (an empty one would fail `out`)
      out.flush();
    }
    std::remove(blocks[k].path.c_str());
  }
  progress.stop();
  if (!error.empty()) std::cerr << "ppcm: internal error: " << error << "\n";
  return failed ? 1 : 0;
}

}  // namespace ppcm::cli
