// `ppcm batch` run as a user runs it: its answers against those of the
// single commands (`ppcm forward --json`, ...), cold and warm-started; the
// shards of a batch merged; a bad line among good ones; --csv; --jobs; the
// refusal of bad batch options.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_ppcm.hpp"

namespace {

using nlohmann::json;

using ppcm_test::Outcome;
const std::string kPrefix = "ppcm_batch_";
std::string write_file(const std::string& name, const std::string& text) {
  return ppcm_test::write_file(kPrefix, name, text);
}
// `ppcm ARGS`, with stdin from `input` when given.
Outcome run(const std::string& args, const std::string* input = nullptr) {
  return ppcm_test::run_ppcm(kPrefix, args, input);
}

std::vector<json> json_lines(const std::string& text) {
  std::vector<json> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) out.push_back(json::parse(line));
  return out;
}

// What may differ between two solves of one question: how the answer was
// reached (iterations, times, the report's message, the search's record).
const std::set<std::string> kHowReached = {"line",        "warm",          "message",         "iterations",
                                           "residual_inf", "solve_time_s", "continuation_steps", "inverse_iterations",
                                           "tracking_steps", "inverse_time_s", "search",        "time_s"};

// a and b the same answer: the same keys and strings, numbers to `tol`
// (relative above 1). Forward: 1e-9 (Newton ends at |r|_inf ~ 1e-14).
void expect_same_answer(const json& a, const json& b, const std::string& where, double tol = 1e-9) {
  if (a.is_object() && b.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (kHowReached.count(it.key())) continue;
      ASSERT_TRUE(b.contains(it.key())) << where << ": no key " << it.key();
      expect_same_answer(*it, b[it.key()], where + "/" + it.key(), tol);
    }
    for (auto it = b.begin(); it != b.end(); ++it) {
      if (!kHowReached.count(it.key())) EXPECT_TRUE(a.contains(it.key())) << where << ": extra key " << it.key();
    }
    return;
  }
  if (a.is_array() && b.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (size_t i = 0; i < a.size(); ++i) expect_same_answer(a[i], b[i], where + "/" + std::to_string(i), tol);
    return;
  }
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    EXPECT_LE(std::abs(x - y), tol * std::max({1.0, std::abs(x), std::abs(y)})) << where << ": " << x << " vs " << y;
    return;
  }
  EXPECT_EQ(a, b) << where;
}

// Ten neighbouring questions: a sweep of psi2 in steps of 0.01 rad under a
// load, then one with its own start (a guessed pose: always cold).
struct Sweep {
  std::vector<std::string> inputs;
  std::string load = "1,-2,0.05";
  std::string jsonl;
};

Sweep forward_sweep() {
  Sweep s;
  for (int k = 0; k < 10; ++k) {
    std::ostringstream u;
    u << "-0.06,0.3,0," << 0.1 + 0.01 * k << ",0.05,-0.2";
    s.inputs.push_back(u.str());
    json line = {{"inputs", u.str()}, {"load", json::array({1, -2, 0.05})}};
    if (k == 9) line["guess-pose"] = json::array({0, 0.25, 0.02});
    s.jsonl += line.dump() + "\n";
  }
  return s;
}

std::vector<json> single_forward_answers(const Sweep& s) {
  std::vector<json> out;
  for (size_t k = 0; k < s.inputs.size(); ++k) {
    std::string args = "forward --json --inputs " + s.inputs[k] + " --load " + s.load;
    if (k == 9) args += " --guess-pose 0,0.25,0.02";
    const Outcome r = run(args);
    EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
    out.push_back(json::parse(r.out));
  }
  return out;
}

TEST(Batch, ForwardAnswersAreTheSingleCommandsColdAndWarm) {
  const Sweep s = forward_sweep();
  const std::vector<json> single = single_forward_answers(s);
  for (const std::string warm : {"off", "verified", "follow"}) {
    const Outcome r = run("batch forward --warm " + warm, &s.jsonl);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::vector<json> lines = json_lines(r.out);
    ASSERT_EQ(lines.size(), single.size());
    int warm_lines = 0;
    for (size_t k = 0; k < lines.size(); ++k) {
      EXPECT_EQ(lines[k]["line"], k);
      EXPECT_EQ(lines[k]["status"], "converged");
      warm_lines += lines[k]["warm"].get<bool>();
      expect_same_answer(lines[k], single[k], "--warm " + warm + " line " + std::to_string(k));
    }
    // Lines 1..8 start from the line before; verified, every fourth held
    // (4, 8) is then solved cold to check; 9 names its own start.
    if (warm == "off") {
      EXPECT_EQ(warm_lines, 0);
    } else if (warm == "verified") {
      EXPECT_GE(warm_lines, 5);
    } else {
      EXPECT_EQ(warm_lines, 8);
    }
  }
}

TEST(Batch, ShardsMergedAreTheWholeBatchOnce) {
  const Sweep s = forward_sweep();
  const Outcome whole = run("batch forward", &s.jsonl);
  ASSERT_EQ(whole.code, 0) << whole.err;
  const std::vector<json> all = json_lines(whole.out);
  std::vector<json> merged;
  for (int i = 0; i < 3; ++i) {
    const Outcome part = run("batch forward --shard " + std::to_string(i) + "/3", &s.jsonl);
    ASSERT_EQ(part.code, 0) << part.err;
    for (const json& j : json_lines(part.out)) {
      EXPECT_EQ(j["line"].get<int>() % 3, i);
      merged.push_back(j);
    }
  }
  std::sort(merged.begin(), merged.end(), [](const json& a, const json& b) { return a["line"] < b["line"]; });
  ASSERT_EQ(merged.size(), all.size());
  for (size_t k = 0; k < merged.size(); ++k) {
    EXPECT_EQ(merged[k]["line"], k);
    expect_same_answer(merged[k], all[k], "line " + std::to_string(k));
  }
}

TEST(Batch, ABadLineIsAnsweredAndTheOthersGoOn) {
  const std::string good = R"({"inputs": [-0.06, 0.3, 0, 0.1, 0.05, -0.2]})";
  const std::string input = good + "\n" + R"({"inputs": [1, 2, 3]})" + "\n" + "not json\n" +
                            R"({"inputs": "-0.06,0.3,0,0.1,0.05,-0.2", "solver": "ceres"})" + "\n" +
                            R"({"inputs": [-0.06, 0.3, 0, 0.1, 0.05, -0.2], "colour": 1})" + "\n" +
                            R"({"inputs": [-0.06, 0.3, 0, 0.1, 0.05, 9]})" + "\n" + good + "\n";
  const Outcome r = run("batch forward", &input);
  EXPECT_EQ(r.code, 1) << r.err;
  const std::vector<json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 7u) << r.out;
  for (size_t k = 0; k < lines.size(); ++k) EXPECT_EQ(lines[k]["line"], k);
  EXPECT_EQ(lines[0]["status"], "converged");
  EXPECT_EQ(lines[6]["status"], "converged");
  for (int k = 1; k <= 5; ++k) EXPECT_EQ(lines[k]["status"], "bad_input") << lines[k];
  // The message of exit 2 of the single command with the same values.
  for (const auto& [k, args] : std::map<int, std::string>{{1, "--inputs 1,2,3"}, {5, "--inputs -0.06,0.3,0,0.1,0.05,9"}}) {
    const Outcome single = run("forward " + args);
    ASSERT_EQ(single.code, 2);
    EXPECT_EQ("ppcm: " + lines[k]["message"].get<std::string>() + "\n", single.err) << k;
  }
  EXPECT_NE(lines[3]["message"].get<std::string>().find("--solver"), std::string::npos) << lines[3];
  EXPECT_NE(lines[4]["message"].get<std::string>().find("colour"), std::string::npos) << lines[4];
}

TEST(Batch, CsvHasAHeaderAndOneRowPerLine) {
  const Sweep s = forward_sweep();
  const std::string input = s.jsonl + R"({"inputs": [1, 2, 3]})" + "\n";
  const std::string path = write_file("csv_input.jsonl", input);
  const Outcome csv = run("batch forward --csv --input " + path);
  const Outcome js = run("batch forward --input " + path);
  EXPECT_EQ(csv.code, 1) << csv.err;
  std::istringstream in(csv.out);
  std::string header, row;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("line,status,warm,q1,psi1,q2,psi2,q3,psi3,fx,fy,mz,pose_x,pose_y,pose_phi,k11,k12,k13,k21,"
                         "k22,k23,k31,k32,k33,stable,stability_margin,energy,limb_order,bending1,bending2,bending3,",
                         0),
            0u)
      << header;
  std::vector<std::string> names;
  std::stringstream hs(header);
  for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
  const auto column = [&](const std::string& name) { return std::find(names.begin(), names.end(), name) - names.begin(); };
  const std::vector<json> lines = json_lines(js.out);
  size_t rows = 0;
  while (std::getline(in, row)) {
    std::vector<std::string> cells;
    std::stringstream rs(row);
    for (std::string c; std::getline(rs, c, ',');) cells.push_back(c);
    ASSERT_LT(rows, lines.size());
    EXPECT_EQ(cells[column("line")], std::to_string(rows));
    EXPECT_EQ(cells[column("status")], lines[rows]["status"].get<std::string>());
    if (lines[rows]["status"] == "converged") {
      EXPECT_NEAR(std::stod(cells[column("pose_x")]), lines[rows]["pose"][0].get<double>(), 1e-9);
      EXPECT_NEAR(std::stod(cells[column("k22")]), lines[rows]["stiffness"][1][1].get<double>(),
                  1e-9 * std::abs(lines[rows]["stiffness"][1][1].get<double>()));
      EXPECT_EQ(cells[column("stable")], "true");
    }
    ++rows;
  }
  EXPECT_EQ(rows, 11u);
}

TEST(Batch, TwoJobsGiveTheAnswersOfOne) {
  const Sweep s = forward_sweep();
  const Outcome one = run("batch forward --jobs 1", &s.jsonl);
  const Outcome two = run("batch forward --jobs 2", &s.jsonl);
  ASSERT_EQ(one.code, 0) << one.err;
  ASSERT_EQ(two.code, 0) << two.err;
  const std::vector<json> a = json_lines(one.out), b = json_lines(two.out);
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(b[k]["line"], k);  // in input order
    expect_same_answer(a[k], b[k], "line " + std::to_string(k));
  }
}

TEST(Batch, InverseAndModesAnswersAreTheSingleCommands) {
  std::string inverse;
  std::vector<std::string> poses;
  for (int k = 0; k < 4; ++k) {
    std::ostringstream p;
    p << 0.002 * k << ",0.24," << 0.01 * k;
    poses.push_back(p.str());
    inverse += json{{"pose", p.str()}}.dump() + "\n";
  }
  const Outcome r = run("batch inverse --solver newton", &inverse);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), poses.size());
  for (size_t k = 0; k < poses.size(); ++k) {
    const Outcome single = run("inverse --json --solver newton --pose " + poses[k]);
    ASSERT_EQ(single.code, 0) << single.err;
    // The inverse backends stop within ~1e-7 of the optimum in the inputs
    // (newton: a tangent step below 1e-10, or "optimal to round-off" at
    // steps of 1e-7 or less): a warm and a cold solve agree to that.
    expect_same_answer(lines[k], json::parse(single.out), "inverse line " + std::to_string(k), 1e-6);
  }
  const std::string modes = R"({"inputs": [-0.04, -0.3, 0, 0, 0.04, 0.3]})" "\n" R"({"inputs": "-0.05,0.1,0,0,0.05,-0.1", "load": "0,-1,0"})" "\n";
  const Outcome m = run("batch modes --jobs 2", &modes);
  ASSERT_EQ(m.code, 0) << m.err;
  const std::vector<json> found = json_lines(m.out);
  ASSERT_EQ(found.size(), 2u);
  const Outcome m0 = run("modes --json --inputs -0.04,-0.3,0,0,0.04,0.3");
  const Outcome m1 = run("modes --json --inputs -0.05,0.1,0,0,0.05,-0.1 --load 0,-1,0");
  expect_same_answer(found[0], json::parse(m0.out), "modes line 0");
  expect_same_answer(found[1], json::parse(m1.out), "modes line 1");
}

TEST(Batch, BadBatchOptionsAreRefusedWithOneLine) {
  const std::string input = R"({"inputs": [-0.06, 0.3, 0, 0.1, 0.05, -0.2]})" "\n";
  for (const auto& [args, named] : std::vector<std::pair<std::string, std::string>>{
           {"batch forward --jobs 0", "--jobs"},
           {"batch forward --shard 3/3", "--shard"},
           {"batch forward --shard x", "--shard"},
           {"batch forward --solver nope", "nope"},
           {"batch forward --time-limit -1", "--time-limit"},
           {"batch forward --input /nonexistent/questions.jsonl", "/nonexistent/questions.jsonl"},
           {"batch forward --warm sometimes", "sometimes"},
           {"batch sideways", "sideways"}}) {
    const Outcome r = run(args, &input);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find(named), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << args << "\n" << r.out;
  }
}

}  // namespace
