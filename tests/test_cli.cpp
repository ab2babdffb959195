// `ppcm` run as a user runs it (docs/cli.md): exit codes 0/1/2, one line on
// stderr naming the bad value, exactly one JSON object with --json.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ppcm/solvers/registry.hpp"  // the backends the tool was built with
#include "run_ppcm.hpp"

namespace {

using ppcm_test::Outcome;
const std::string kPrefix = "ppcm_cli_";
Outcome run(const std::string& args) { return ppcm_test::run_ppcm(kPrefix, args); }

void expect_refused(const std::string& args, const std::string& named) {
  const Outcome r = run(args);
  EXPECT_EQ(r.code, 2) << args << "\nstdout: " << r.out << "\nstderr: " << r.err;
  EXPECT_NE(r.err.find(named), std::string::npos) << args << "\nstderr: " << r.err;
  // One line on stderr, nothing that looks like an answer on stdout.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

std::string write_file(const std::string& name, const std::string& text) {
  return ppcm_test::write_file(kPrefix, name, text);
}

const std::string kBent = "--inputs -0.06,0.3,0,0.1,0.05,-0.2 --load 1,-2,0.05";

TEST(Cli, ModelPrintsTheDefaultThatReadsBack) {
  const Outcome r = run("model");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["links"]["length"].template get<double>(), 0.25);
  EXPECT_EQ(j["discretization"]["segments"].get<int>(), 20);
  const std::string path = write_file("default.json", r.out);
  const Outcome again = run("model --model " + path);
  EXPECT_EQ(again.code, 0);
  EXPECT_EQ(nlohmann::json::parse(again.out), j);
}

TEST(Cli, ForwardJsonHasTheInterfaceKeys) {
  const Outcome r = run("forward --json " + kBent);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);  // exactly one object: parse fails on trailing text
  for (const char* key : {"status", "message", "pose", "tip_wrenches", "compliance", "stiffness", "stable",
                          "stability_margin", "limb_order", "bending", "solver", "segments", "iterations",
                          "residual_inf", "solve_time_s", "limbs"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["status"], "converged");
  EXPECT_EQ(j["solver"], "newton");
  EXPECT_EQ(j["limb_order"], "1-2-3");
  EXPECT_EQ(j["limbs"].size(), 3u);
  EXPECT_EQ(j["limbs"][0]["joint_angles"].size(), 20u);
  EXPECT_EQ(j["limbs"][0]["points"].size(), 22u);  // base, 20 joints, tip
  // The platform balances the strips: the load equals the sum of the tip
  // wrenches' forces (the wrenches act on the strips, the platform gets -F).
  double fx = 0, fy = 0;
  for (const auto& w : j["tip_wrenches"]) {
    fx += w[0].template get<double>();
    fy += w[1].template get<double>();
  }
  EXPECT_NEAR(fx, 1.0, 1e-9);
  EXPECT_NEAR(fy, -2.0, 1e-9);
  // The first strip starts at its base point, on the rail at q1.
  EXPECT_NEAR(j["limbs"][0]["points"][0][0].template get<double>(), -0.06, 1e-12);
  EXPECT_NEAR(j["limbs"][0]["points"][0][1].template get<double>(), 0.0, 1e-12);
}

TEST(Cli, TextOutputForPeople) {
  const Outcome r = run("forward " + kBent);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("status      converged"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stiffness"), std::string::npos);
  EXPECT_NE(r.out.find("stable"), std::string::npos);
}

TEST(Cli, SegmentsAndAxialComplianceOverrideTheModel) {
  const Outcome r = run(std::string("forward --json --segments 7 --axial-compliance ") + kBent);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["segments"], 7);
  EXPECT_EQ(j["limbs"][1]["joint_angles"].size(), 7u);
  EXPECT_EQ(j["axial_compliance"], true);
}

TEST(Cli, BadInputIsRefusedNamingTheValue) {
  expect_refused("forward --inputs -0.04,0,0,0,0.04", "--inputs");             // five values
  expect_refused("forward --inputs -0.04,0,0,0,0.04,0,1", "got 7");
  expect_refused("forward --inputs -0.04,abc,0,0,0.04,0", "'abc'");
  expect_refused("forward --inputs -0.04,nan,0,0,0.04,0", "'nan'");
  expect_refused("forward --inputs -0.04,0,0,0,0.04,inf", "'inf'");
  expect_refused("forward --inputs '-0.04, 0,0,0,0.04,0'", "' 0'");
  expect_refused("forward --inputs 0.5,0,0,0,0.04,0", "q1 = 0.5");
  expect_refused("forward --inputs -0.04,0,0,3,0.04,0", "psi2 = 3");
  expect_refused(std::string("forward --segments 0 ") + kBent, "'0'");
  expect_refused(std::string("forward --segments 5001 ") + kBent, "'5001'");
  expect_refused(std::string("forward --load 1,2 ") + kBent.substr(0, 37), "--load");
  expect_refused(std::string("forward --solver bogus ") + kBent, "'bogus'");
  expect_refused(std::string("forward --no-such-flag ") + kBent, "--no-such-flag");
  expect_refused("forward", "--inputs");
  expect_refused("forward --guess-pose 0,0.2 --inputs -0.04,0,0,0,0.04,0", "--guess-pose");
}

TEST(Cli, BrokenModelFilesAreRefusedNamingTheKey) {
  const Outcome model = run("model");
  auto j = nlohmann::json::parse(model.out);
  j["links"]["length"] = -0.25;
  expect_refused("model --model " + write_file("negative.json", j.dump()), "links.length");
  j = nlohmann::json::parse(model.out);
  j["rails"][1]["direction"] = {0, 0};
  expect_refused("forward --inputs -0.04,0,0,0,0.04,0 --model " + write_file("rail.json", j.dump()),
                 "rails[1].direction");
  j = nlohmann::json::parse(model.out);
  j["limits"]["prismatic"] = {0.2, -0.2};
  expect_refused("model --model " + write_file("limits.json", j.dump()), "limits.prismatic");
  j = nlohmann::json::parse(model.out);
  j.erase("platform");
  expect_refused("model --model " + write_file("missing.json", j.dump()), "platform");
  expect_refused("model --model " + write_file("syntax.json", "{\"links\": "), "syntax.json");
  expect_refused("model --model /nonexistent/model.json", "/nonexistent/model.json");
}

TEST(Cli, UnreachableInputsExitOneWithAStatusAndNoPose) {
  auto j = nlohmann::json::parse(run("model").out);
  j["limits"]["prismatic"] = {-1.0, 1.0};
  const std::string path = write_file("long_rails.json", j.dump());
  const Outcome r = run("forward --json --inputs -0.6,0,0,0,0.6,0 --model " + path);
  EXPECT_EQ(r.code, 1) << r.err;
  const auto out = nlohmann::json::parse(r.out);
  EXPECT_NE(out["status"], "converged");
  EXPECT_FALSE(out["message"].get<std::string>().empty());
  EXPECT_TRUE(out["pose"].is_null());
  EXPECT_TRUE(out["stiffness"].is_null());
  EXPECT_TRUE(out["tip_wrenches"].is_null());
}

TEST(Cli, GuessPoseStartsFromThere) {
  const Outcome r = run(std::string("forward --json --guess-pose 0,0.248,0.02 ") + kBent);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const Outcome c = run("forward --json " + kBent);
  const auto a = nlohmann::json::parse(r.out), b = nlohmann::json::parse(c.out);
  EXPECT_EQ(a["continuation_steps"], 0);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a["pose"][i].template get<double>(), b["pose"][i].template get<double>(), 1e-9);
}

TEST(Cli, InverseJsonHasTheInterfaceKeysAndTheDriveAngles) {
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Outcome r = run("inverse --json --pose 0.01,0.24,0.05");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"status", "message", "inputs", "motor_angles", "objective", "pose_error", "pose",
                          "tip_wrenches", "compliance", "stiffness", "stable", "limb_order", "bending", "limbs"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["objective"]["name"], "nearest");
  ASSERT_EQ(j["inputs"].size(), 6u);
  // docs/model.md §10: q = R/2 (phi1 + phi2), psi = R/(2r) (phi1 - phi2), R = 0.015, r = 0.010.
  for (int k = 0; k < 3; ++k) {
    const double p1 = j["motor_angles"][k][0].template get<double>(), p2 = j["motor_angles"][k][1].template get<double>();
    EXPECT_NEAR(0.015 / 2 * (p1 + p2), j["inputs"][2 * k].template get<double>(), 1e-12);
    EXPECT_NEAR(0.015 / (2 * 0.010) * (p1 - p2), j["inputs"][2 * k + 1].template get<double>(), 1e-12);
  }
  // The equilibrium at those inputs is at the asked pose.
  EXPECT_NEAR(j["pose"][0].template get<double>(), 0.01, 1e-8);
  EXPECT_NEAR(j["pose"][1].template get<double>(), 0.24, 1e-8);
  EXPECT_NEAR(j["pose"][2].template get<double>(), 0.05, 1e-8);
}

TEST(Cli, InverseUnreachablePoseExitsOne) {
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Outcome r = run("inverse --json --pose 0,0.3,0");
  EXPECT_EQ(r.code, 1) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NE(j["status"], "converged");
  EXPECT_EQ(j["meets_request"], false);
  EXPECT_TRUE(j["inputs"].is_null());
}


TEST(Cli, InverseShowsNoObjectiveValueWhereItCannotBeEvaluated) {
  // At the straight pose (0, L, 0) the strips are straight and inextensible:
  // the compliance is singular, so max-stiffness has no value at the start
  // and a local solve cannot leave it. Its point is shown, its value is not.
  if (!ppcm::has_inverse_backend("nlopt")) GTEST_SKIP() << "needs nlopt (PPCM_WITH_NLOPT=OFF)";
  const Outcome r = run("inverse --json --pose 0,0.25,0 --objective max-stiffness --direction 0,1,0 --search local --solver nlopt");
  EXPECT_EQ(r.code, 1) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "numerical_failure");
  // The backend's own failure, and solve_inverse's word on the point returned.
  EXPECT_NE(j["message"].template get<std::string>().find("cannot be evaluated"), std::string::npos) << j["message"];
  EXPECT_NE(j["message"].template get<std::string>().find("no objective value at the point returned"), std::string::npos)
      << j["message"];
  EXPECT_EQ(j["inputs"].size(), 6u);
  EXPECT_TRUE(j["objective"]["value"].is_null()) << j["objective"];
  // The text form says so instead of printing a number.
  const Outcome text = run("inverse --pose 0,0.25,0 --objective max-stiffness --direction 0,1,0 --search local --solver nlopt");
  EXPECT_NE(text.out.find("cannot be evaluated at these inputs"), std::string::npos) << text.out;
}
TEST(Cli, InverseBadInputIsRefusedNamingTheValue) {
  expect_refused("inverse --pose 0.01,0.24", "--pose");
  expect_refused("inverse --pose 0.01,0.24,nan", "'nan'");
  expect_refused("inverse --pose 0,0.24,0 --objective fastest", "'fastest'");
  expect_refused("inverse --pose 0,0.24,0 --objective target-stiffness", "--target-stiffness");
  expect_refused("inverse --pose 0,0.24,0 --objective target-stiffness --target-stiffness 1,2,3,4,5,6,7,8,9",
                 "symmetric");
  expect_refused("inverse --pose 0,0.24,0 --objective target-stiffness --target-stiffness -1,0,0,0,1,0,0,0,1",
                 "positive definite");
  expect_refused("inverse --pose 0,0.24,0 --objective max-stiffness", "--direction");
  expect_refused("inverse --pose 0,0.24,0 --objective max-stiffness --direction 0,0,0", "'0,0,0'");
  expect_refused("inverse --pose 0,0.24,0 --start-inputs 0.5,0,0,0,0.04,0", "q1 = 0.5");
  expect_refused("inverse --pose 0,0.24,0 --solver bogus", "'bogus'");
}

// Working modes through the tool: the mirror-symmetric inward-leaning inputs
// hold two mirror-image stable equilibria (x = -+1.3 mm, tests/test_modes.cpp).
const std::string kMirror = "--inputs -0.04,-0.3,0,0,0.04,0.3";

TEST(Cli, ModesListsStableFirstWithEveryForwardKey) {
  const Outcome r = run("modes " + kMirror + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"status", "message", "inputs", "load", "starts_tried", "modes"})
    EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_GE(j["modes"].size(), 2u);
  EXPECT_TRUE(j["modes"][0]["stable"].get<bool>());
  EXPECT_TRUE(j["modes"][1]["stable"].get<bool>());
  // The two stable ones are mirror images: x and phi of opposite signs.
  EXPECT_NEAR(j["modes"][0]["pose"][0].get<double>(), -j["modes"][1]["pose"][0].get<double>(), 1e-9);
  bool seen_unstable = false;
  for (const auto& m : j["modes"]) {
    for (const char* key : {"pose", "tip_wrenches", "compliance", "stable", "stability_margin", "limb_order", "bending",
                            "limbs", "energy"})
      EXPECT_TRUE(m.contains(key)) << key;
    if (!m["stable"].get<bool>()) seen_unstable = true;
    else EXPECT_FALSE(seen_unstable) << "stable modes come first";
  }
  EXPECT_NE(j["message"].get<std::string>().find("not a proof"), std::string::npos);
}

TEST(Cli, GuessFileRestartsFromTheModeWritten) {
  const Outcome modes = run("modes " + kMirror + " --json");
  ASSERT_EQ(modes.code, 0) << modes.err;
  const auto all = nlohmann::json::parse(modes.out);
  // Each stable mode, written as a forward answer, read back with --guess.
  for (int k = 0; k < 2; ++k) {
    const std::string file = write_file("mode" + std::to_string(k) + ".json", all["modes"][k].dump());
    const Outcome r = run("forward " + kMirror + " --guess " + file + " --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_LE(j["iterations"].get<int>(), 1) << "a converged state needs no Newton step";
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(j["pose"][c].get<double>(), all["modes"][k]["pose"][c].get<double>(), 1e-12);
  }
}

// The untimed warm-up on a 4-segment copy of the model (docs/cli.md,
// solve_time_s) must leave nothing behind that changes the timed solve: its
// workspaces are sized for 4 segments, the answer's for 20 (or 7, for a
// size below the default). Every key but the time is the same, to the bit.
TEST(Cli, TheWarmUpLeavesTheAnswerAsTheColdSolveGivesIt) {
  const std::string mode_file = write_file("warm_up_mode.json", run("forward --json " + kBent).out);
  for (const std::string& args :
       {kBent, kBent + " --segments 7", kBent + " --guess-pose 0,0.248,0.02", kBent + " --guess " + mode_file,
        kMirror + " --bending -1,1,1", kBent + " --solver ceres"}) {
    const Outcome warm = run("forward --json " + args), cold = run("forward --json --cold " + args);
    ASSERT_EQ(warm.code, 0) << args << "\n" << warm.err;
    ASSERT_EQ(cold.code, 0) << args << "\n" << cold.err;
    auto w = nlohmann::json::parse(warm.out), c = nlohmann::json::parse(cold.out);
    EXPECT_GT(w["solve_time_s"].get<double>(), 0.0);
    w.erase("solve_time_s");
    c.erase("solve_time_s");
    EXPECT_EQ(w, c) << args;
  }
}

TEST(Cli, BendingAndGuessPoseChooseTheMirrorImage) {
  for (const char* bending : {"-1,-1,1", "-1,1,1"}) {
    const Outcome r = run("forward " + kMirror + " --bending " + bending + " --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    const std::string got = std::to_string(j["bending"][0].get<int>()) + "," + std::to_string(j["bending"][1].get<int>()) +
                            "," + std::to_string(j["bending"][2].get<int>());
    EXPECT_EQ(got, bending);
    // The same one by its pose.
    std::ostringstream pose;
    pose.precision(12);
    pose << j["pose"][0].get<double>() << "," << j["pose"][1].get<double>() << "," << j["pose"][2].get<double>();
    const auto g = nlohmann::json::parse(run("forward " + kMirror + " --guess-pose " + pose.str() + " --json").out);
    EXPECT_NEAR(g["pose"][0].get<double>(), j["pose"][0].get<double>(), 1e-9) << bending;
  }
  // A signature that no stable equilibrium has: exit 1, and the ones found are named.
  const Outcome none = run("forward " + kMirror + " --bending 1,1,1 --json");
  EXPECT_EQ(none.code, 1) << none.out;
  EXPECT_NE(nlohmann::json::parse(none.out)["message"].get<std::string>().find("bendings found"), std::string::npos);
}

TEST(Cli, PathReportsTheFoldAndSnapOfACompressiveRamp) {
  if (!ppcm::has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  const Outcome r = run("path --inputs -0.05,0.1,0,0,0.05,-0.1 --to-load 0.45,-9,0 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::vector<std::string> types;
  for (const auto& e : j["events"]) types.push_back(e["type"].get<std::string>());
  ASSERT_GE(types.size(), 2u);
  EXPECT_EQ(types[0], "fold");
  EXPECT_EQ(types[1], "snap");
  EXPECT_TRUE(j["end"]["stable"].get<bool>());
  EXPECT_DOUBLE_EQ(j["points"].back()["t"].get<double>(), 1.0);
  for (const auto& p : j["points"])
    for (const char* key : {"t", "inputs", "load", "pose", "stable", "stability_margin", "bending", "limb_order"})
      EXPECT_TRUE(p.contains(key)) << key;
}

// --snap-solver picks the snap's descent: Newton's lands on the same
// equilibrium as the default Ipopt's (both to the corrector's 1e-10; the
// snap pose is compared to 1e-8); an unknown name is bad input, named.
TEST(Cli, PathSnapSolverChoosesTheDescent) {
  if (!ppcm::has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  const std::string ramp = "path --inputs -0.05,0.1,0,0,0.05,-0.1 --to-load 0.45,-9,0 --json";
  auto snap_of = [](const nlohmann::json& j) {
    for (const auto& e : j["events"])
      if (e["type"] == "snap") return e;
    return nlohmann::json();
  };
  const Outcome by_ipopt = run(ramp), by_newton = run(ramp + " --snap-solver newton");
  ASSERT_EQ(by_ipopt.code, 0) << by_ipopt.err;
  ASSERT_EQ(by_newton.code, 0) << by_newton.err;
  const auto a = snap_of(nlohmann::json::parse(by_ipopt.out)), b = snap_of(nlohmann::json::parse(by_newton.out));
  ASSERT_FALSE(a.is_null());
  ASSERT_FALSE(b.is_null());
  EXPECT_NE(a["message"].get<std::string>().find("found by ipopt"), std::string::npos) << a["message"];
  EXPECT_NE(b["message"].get<std::string>().find("found by newton"), std::string::npos) << b["message"];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a["pose"][k].get<double>(), b["pose"][k].get<double>(), 1e-8) << k;
  const Outcome bad = run(ramp + " --snap-solver simplex");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--snap-solver"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("simplex"), std::string::npos) << bad.err;
}

TEST(Cli, ModesPathAndStartOptionsRefuseBadInput) {
  expect_refused("modes --inputs 0,0,0", "--inputs");
  expect_refused("modes " + kMirror + " --solver bogus", "'bogus'");
  expect_refused("path " + kMirror, "--to-inputs");
  expect_refused("path " + kMirror + " --to-inputs 0.5,0,0,0,0.04,0", "q1 = 0.5");
  expect_refused("path " + kMirror + " --to-load 1,2", "--to-load");
  expect_refused("forward " + kMirror + " --bending 1,0,1", "--bending");
  expect_refused("forward " + kMirror + " --guess /nonexistent/file.json", "/nonexistent/file.json");
  expect_refused("forward " + kMirror + " --guess " + write_file("bad.json", "{\"pose\": [0, 0.25, 0]}"),
                 "no equilibrium");
  expect_refused("forward " + kMirror + " --guess-pose 0,0.25,0 --guess " + write_file("x.json", "{}"), "--guess");
}

TEST(Cli, VersionAndEarlyRefusalOfAPoseOutOfReach) {
  const Outcome v = run("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_EQ(v.out.rfind("ppcm ", 0), 0u) << v.out;
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  // 200 m away: refused before any set-up, even at 5000 segments, with the reason.
  const Outcome r = run("inverse --pose 200,0,0 --segments 5000 --json");
  EXPECT_EQ(r.code, 1) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "infeasible");
  EXPECT_NE(j["message"].get<std::string>().find("out of reach"), std::string::npos) << j["message"];
  EXPECT_TRUE(j["inputs"].is_null());
}

TEST(Cli, ANearlySymmetricTargetIsSymmetrisedAndSaysSo) {
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  // 0.5 against 0.49: relative asymmetry 7e-7 of |K|, within 1e-3.
  const Outcome r = run("inverse --pose 0.01,0.24,0.05 --objective target-stiffness "
                        "--target-stiffness 1000,0.5,0,0.49,20000,0,0,0,50 --json");
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["target_symmetrized"].get<bool>());
  expect_refused("inverse --pose 0,0.24,0 --objective target-stiffness --target-stiffness 1000,50,0,0,20000,0,0,0,50",
                 "asymmetry");
}

TEST(Cli, TimeLimitsEndModesAndPathWithWhatWasFound) {
  // 2 ms: a third of what the seeded search needs (about 6 ms on the
  // development machine, where 5 ms, the limit here before, was sometimes
  // enough). The modes found so far come with the answer (2 of them in
  // about half the runs here), unless the hard stop answers first (no
  // modes): on a loaded machine the analysis of an equilibrium can outlast
  // the 10 % of the limit left to it.
  const Outcome m = run("modes " + kMirror + " --time-limit 0.002 --json");
  EXPECT_EQ(m.code, 1) << m.err;
  const auto jm = nlohmann::json::parse(m.out);
  EXPECT_EQ(jm["status"], "time_limit");
  if (jm.contains("modes")) EXPECT_TRUE(jm["modes"].is_array());
  // 20 ms: the start equilibrium (~2 ms) is found, the ramp is cut; on a
  // slow machine the limit may already end the start solve.
  if (!ppcm::has_forward_backend("ipopt")) GTEST_SKIP() << "needs ipopt, a path's default snap_solver (PPCM_WITH_IPOPT=OFF)";
  const Outcome p = run("path --inputs -0.05,0.1,0,0,0.05,-0.1 --to-load 0.45,-9,0 --time-limit 0.02 --json");
  EXPECT_EQ(p.code, 1) << p.err;
  const auto jp = nlohmann::json::parse(p.out);
  EXPECT_EQ(jp["status"], "time_limit");
  if (jp.contains("points") && !jp["points"].empty()) {
    ASSERT_FALSE(jp["events"].empty());
    EXPECT_EQ(jp["events"].back()["type"], "limit");
    EXPECT_LT(jp["points"].back()["t"].get<double>(), 1.0);
  }
  expect_refused("modes " + kMirror + " --time-limit 0", "--time-limit");
  expect_refused("path " + kMirror + " --to-load 0,-1,0 --time-limit nan", "--time-limit");
}

// Runs `args` and returns the outcome with its wall time [s].
Outcome run_timed(const std::string& args, double* seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  Outcome r = run(args);
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

// The time limit of the whole process, with 1 s for its start and end
// (loading, freeing a large model), which main() does not see: generous
// for a loaded machine.
constexpr double kProcessOverheadSeconds = 1.0;

TEST(Cli, EverySolvingCommandAnswersWithinItsTimeLimit) {
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  struct Case {
    std::string args;
    double limit;
  };
  // (n = 1000 from a guessed pose was here too while its energy descent was
  // O(n^3), minutes; it now takes ~70 ms, and under a short limit it answers
  // with the best of the bows it finished, which may be found in time.)
  // Each takes longer without a limit: n = 5000 (the continuation, ~60 ms:
  // the solver stops itself), a load path of 500 steps at n = 5000 (~3 s,
  // 6 ms a point; at n = 1000 and 50 steps it took 10 s while its factor was
  // dense, and now 50 ms), the global searches (~50 ms and ~90 ms on the
  // development machine; they were 0.3 s and 1 s before the O(n)
  // compliance gradient, when their limits here were 0.05 and 0.1 s).
  const std::vector<Case> cases = {
      {"forward --inputs -0.06,0.3,0,0.1,0.05,-0.2 --segments 5000", 0.01},
      {"path --inputs -0.06,0.3,0,0.1,0.05,-0.2 --segments 5000 --steps 500 --to-load 0,-1,0", 0.5},
      {"inverse --pose 0.01,0.24,0.05 --objective target-stiffness --target-stiffness 800,0,0,0,30000,0,0,0,40", 0.005},
      {"stiffness-range --pose 0.01,0.24,0.05", 0.01},
  };
  for (const Case& c : cases) {
    double seconds = 0;
    const Outcome r = run_timed(c.args + " --json --time-limit " + std::to_string(c.limit), &seconds);
    EXPECT_EQ(r.code, 1) << c.args << "\n" << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["status"], "time_limit") << c.args << ": " << r.out.substr(0, 300);
    EXPECT_LE(seconds, c.limit + kProcessOverheadSeconds) << c.args;
    // Nothing that looks like an answer: no pose of an equilibrium (the
    // pose of stiffness-range is the one asked; the directions it finished
    // in time keep their range).
    if (j.contains("pose") && c.args.rfind("stiffness-range", 0) != 0) EXPECT_TRUE(j["pose"].is_null()) << c.args;
  }
  expect_refused("forward --inputs -0.06,0.3,0,0.1,0.05,-0.2 --time-limit -1", "--time-limit");
  expect_refused("inverse --pose 0,0.24,0 --time-limit abc", "--time-limit");
}

TEST(Cli, InputsOutOfReachAreRefusedBeforeAnySolve) {
  // Rails of +-1.5 m: the bases of strips 1 and 3 pulled 2.8 m apart.
  Outcome m = run("model");
  ASSERT_EQ(m.code, 0);
  auto j = nlohmann::json::parse(m.out);
  j["limits"]["prismatic"] = {-1.5, 1.5};
  const std::string path = write_file("long_rails.json", j.dump());
  const Outcome r = run("forward --model " + path + " --inputs -1.4,0,0,0,1.4,0 --segments 5000 --json");
  std::remove(path.c_str());
  EXPECT_EQ(r.code, 1) << r.err;
  const auto a = nlohmann::json::parse(r.out);
  EXPECT_EQ(a["status"], "infeasible");
  EXPECT_NE(a["message"].get<std::string>().find("out of reach"), std::string::npos) << a["message"];
  EXPECT_EQ(a["iterations"], 0);
  // At 5000 segments any solve takes seconds; the refusal takes none.
  EXPECT_LT(a["solve_time_s"].get<double>(), 0.1);
}

}  // namespace

// stiffness-range: the INTERFACE keys, each extreme ordered and its inputs
// within the limits; the greatest along x is what `inverse --objective
// max-stiffness --direction 1,0,0` reaches (both are polished optima of the
// same compliance: 1e-6 relative covers their stationarity tolerances).
TEST(Cli, StiffnessRangeBracketsTheMaxStiffnessInverse) {
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Outcome r = run("stiffness-range --pose 0,0.2,0 --direction 1,1,0 --json");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"status", "message", "pose", "load", "directions"}) EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_EQ(j["directions"].size(), 4u);
  for (const auto& d : j["directions"]) {
    EXPECT_GT(d["min"].get<double>(), 0.0);
    EXPECT_LT(d["min"].get<double>(), d["max"].get<double>());
    for (const char* key : {"min_inputs", "max_inputs"}) {
      ASSERT_EQ(d[key].size(), 6u);
      for (int k = 0; k < 6; ++k) EXPECT_LE(std::abs(d[key][k].get<double>()), k % 2 ? 2.0944 : 0.2);
    }
  }
  const Outcome m = run("inverse --pose 0,0.2,0 --objective max-stiffness --direction 1,0,0 --json");
  ASSERT_EQ(m.code, 0) << m.out;
  const auto i = nlohmann::json::parse(m.out);
  EXPECT_EQ(i["search"]["strategy"], "global");
  EXPECT_FALSE(i["search"]["quick_sampling"].get<bool>());  // a maximum needs the whole set
  const double k_inverse = 1.0 / i["compliance"][0][0].get<double>();
  EXPECT_GE(j["directions"][0]["max"].get<double>(), k_inverse * (1 - 1e-6));
  expect_refused("stiffness-range --pose 0,0.2,0 --direction 0,0,0", "--direction");
  const Outcome far = run("stiffness-range --pose 0,5,0 --json");  // refused before any sampling
  EXPECT_EQ(far.code, 1);
  EXPECT_NE(nlohmann::json::parse(far.out)["message"].get<std::string>().find("out of reach"), std::string::npos);
  expect_refused("stiffness-range --pose 0,0.2", "--pose");
}

// An unattainable target: exit 1, the nearest attainable point with its
// relative error per principal direction (the largest of which is what the
// message states), and --search local runs no global search.
TEST(Cli, AnUnattainableTargetGivesTheNearestAttainable) {
  if (!ppcm::has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Outcome r = run("inverse --pose 0,0.2,0 --objective target-stiffness --target-stiffness 3000,0,0,0,3000,0,0,0,3 --json");
  ASSERT_EQ(r.code, 1) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "infeasible");
  EXPECT_FALSE(j["meets_request"].get<bool>());
  ASSERT_TRUE(j["stable"].get<bool>());
  ASSERT_EQ(j["target_relative_errors"].size(), 3u);
  double largest = 0;
  for (const auto& e : j["target_relative_errors"]) largest = std::max(largest, std::abs(e.get<double>()));
  EXPECT_GT(largest, 0.01);
  EXPECT_EQ(j["search"]["strategy"], "global");
  EXPECT_FALSE(j["search"]["quick_sampling"].get<bool>());  // not met there: the whole sampling followed
  const Outcome local = run("inverse --pose 0,0.2,0 --objective nearest --search local --json");
  EXPECT_EQ(nlohmann::json::parse(local.out)["search"]["strategy"], "local");
  expect_refused("inverse --pose 0,0.2,0 --search everywhere", "--search");
}
