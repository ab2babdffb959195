// Model files (docs/model.md §12): the default template, round trips, and that
// every refusal names the key path and the offending value.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "ppcm/core/model_json.hpp"

namespace {

using nlohmann::json;
using ppcm::Model;
using ppcm::ModelError;

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The ModelError message, or a marker when the input was wrongly accepted.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const ModelError& e) {
    return e.what();
  }
  return "<accepted>";
}
std::string parse_error(const json& j) { return error_of([&] { ppcm::model_from_json(j); }); }
std::string validate_error(const Model& m) { return error_of([&] { ppcm::validate(m); }); }

void expect_same(const Model& a, const Model& b) {
  for (int i = 0; i < ppcm::kNumLimbs; ++i) {
    SCOPED_TRACE("limb " + std::to_string(i));
    EXPECT_EQ(a.strips[i].length, b.strips[i].length);
    EXPECT_EQ(a.strips[i].width, b.strips[i].width);
    EXPECT_EQ(a.strips[i].thickness, b.strips[i].thickness);
    EXPECT_EQ(a.strips[i].youngs_modulus, b.strips[i].youngs_modulus);
    EXPECT_EQ(a.rails[i].origin, b.rails[i].origin);
    EXPECT_EQ(a.rails[i].direction, b.rails[i].direction);
    EXPECT_EQ(a.attachments[i], b.attachments[i]);
    EXPECT_EQ(a.clamp_angles[i], b.clamp_angles[i]);
  }
  EXPECT_EQ(a.prismatic_limits.min, b.prismatic_limits.min);
  EXPECT_EQ(a.prismatic_limits.max, b.prismatic_limits.max);
  EXPECT_EQ(a.revolute_limits.min, b.revolute_limits.min);
  EXPECT_EQ(a.revolute_limits.max, b.revolute_limits.max);
  EXPECT_EQ(a.drive.wheel_radius, b.drive.wheel_radius);
  EXPECT_EQ(a.drive.passive_radius, b.drive.passive_radius);
  EXPECT_EQ(a.discretization.segments, b.discretization.segments);
  EXPECT_EQ(a.discretization.axial_compliance, b.discretization.axial_compliance);
}

// A file name of its own per process, so parallel test runs do not collide.
std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "ppcm_model_json_" + std::to_string(::getpid()) + "_" + name;
}
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = temp_path(name);
  std::ofstream(path) << text;
  return path;
}

TEST(ModelJson, DefaultRoundTripsExactly) {
  const Model m = ppcm::default_model();
  EXPECT_NO_THROW(ppcm::validate(m));
  const json j = ppcm::model_to_json(m);
  expect_same(ppcm::model_from_json(j), m);
  // Through text too: that is how users copy the template.
  expect_same(ppcm::model_from_json(json::parse(j.dump(2))), m);
  EXPECT_EQ(json(ppcm::model_to_json(ppcm::model_from_json(j))), j);
}

TEST(ModelJson, DefaultPrintsTheValuesOfModelMd) {
  const json j = ppcm::model_to_json(ppcm::default_model());
  for (const char* key : {"links", "rails", "platform", "limits", "drive", "discretization"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j.size(), 6u);

  const json& links = j["links"];
  ASSERT_TRUE(links.is_object()) << "three equal strips are written as one object";
  EXPECT_EQ(links["length"].get<double>(), 0.25);
  EXPECT_EQ(links["width"].get<double>(), 0.010);
  EXPECT_EQ(links["thickness"].get<double>(), 0.0005);
  EXPECT_EQ(links["youngs_modulus"].get<double>(), 206e9);
  const double ei = links["youngs_modulus"].get<double>() * links["width"].get<double>() *
                    std::pow(links["thickness"].get<double>(), 3) / 12.0;
  // The specification prints EI = 0.0214583 (6 digits, 1.6e-6 below the exact
  // 0.02145833...): within half a unit of its last digit, and 1e-6 relative of
  // the exact value.
  EXPECT_NEAR(ei, 0.0214583, 0.5e-7);
  EXPECT_NEAR(ei, 0.02145833333, 0.02145833333 * 1e-6);
  EXPECT_EQ(ppcm::default_model().strips[0].bending_stiffness(), ppcm::model_from_json(j).strips[0].bending_stiffness());

  ASSERT_EQ(j["rails"].size(), 3u);
  for (const json& rail : j["rails"]) {
    EXPECT_EQ(rail["origin"], json::array({0.0, 0.0}));
    EXPECT_EQ(rail["direction"], json::array({1.0, 0.0}));
  }
  EXPECT_EQ(j["platform"]["attachments"], json::parse("[[-0.04, 0], [0, 0], [0.04, 0]]"));
  EXPECT_EQ(j["platform"]["clamp_angles"], json::parse("[0, 0, 0]"));
  EXPECT_EQ(j["limits"]["prismatic"], json::parse("[-0.2, 0.2]"));
  EXPECT_DOUBLE_EQ(j["limits"]["revolute"][0].get<double>(), -2.0 * M_PI / 3.0);
  EXPECT_DOUBLE_EQ(j["limits"]["revolute"][1].get<double>(), 2.0 * M_PI / 3.0);
  EXPECT_EQ(j["drive"]["wheel_radius"].get<double>(), 0.015);
  EXPECT_EQ(j["drive"]["passive_radius"].get<double>(), 0.010);
  EXPECT_EQ(j["discretization"]["segments"].get<int>(), 20);
  EXPECT_EQ(j["discretization"]["axial_compliance"].get<bool>(), false);
}

TEST(ModelJson, ListOfThreeLinks) {
  json j = ppcm::model_to_json(ppcm::default_model());
  const json strip = j["links"];
  j["links"] = json::array({strip, strip, strip});
  j["links"][0]["length"] = 0.2;
  j["links"][2]["thickness"] = 0.0004;
  const Model m = ppcm::model_from_json(j);
  EXPECT_EQ(m.strips[0].length, 0.2);
  EXPECT_EQ(m.strips[1].length, 0.25);
  EXPECT_EQ(m.strips[2].length, 0.25);
  EXPECT_EQ(m.strips[2].thickness, 0.0004);

  const json written = ppcm::model_to_json(m);
  ASSERT_TRUE(written["links"].is_array()) << "unequal strips are written as a list";
  EXPECT_EQ(written["links"], j["links"]);
  expect_same(ppcm::model_from_json(written), m);
}

TEST(ModelJson, ListOfThreeEqualLinksIsWrittenAsOneObject) {
  json j = ppcm::model_to_json(ppcm::default_model());
  j["links"] = json::array({j["links"], j["links"], j["links"]});
  EXPECT_TRUE(ppcm::model_to_json(ppcm::model_from_json(j))["links"].is_object());
}

TEST(ModelJson, RailDirectionIsNormalised) {
  json j = ppcm::model_to_json(ppcm::default_model());
  j["rails"][0]["direction"] = {3, 4};
  j["rails"][1]["direction"] = {0, -2};
  j["rails"][2]["direction"] = {1e-3, 0};
  const Model m = ppcm::model_from_json(j);
  EXPECT_NEAR(m.rails[0].direction.x(), 0.6, 1e-15);
  EXPECT_NEAR(m.rails[0].direction.y(), 0.8, 1e-15);
  EXPECT_NEAR(m.rails[0].direction.norm(), 1.0, 1e-15);
  EXPECT_EQ(m.rails[1].direction, Eigen::Vector2d(0, -1));
  EXPECT_EQ(m.rails[2].direction, Eigen::Vector2d(1, 0));
  // Huge and tiny components: |d|^2 would overflow (underflow) on its own.
  j["rails"][0]["direction"] = {1e300, 0};
  j["rails"][1]["direction"] = {0, -1e-300};
  const Model huge = ppcm::model_from_json(j);
  // To rounding: the scaled norm divides once more than the plain one.
  EXPECT_TRUE(huge.rails[0].direction.isApprox(Eigen::Vector2d(1, 0), 1e-15)) << huge.rails[0].direction.transpose();
  EXPECT_TRUE(huge.rails[1].direction.isApprox(Eigen::Vector2d(0, -1), 1e-15)) << huge.rails[1].direction.transpose();
  // A written model with a normalised oblique rail reads back bit for bit.
  expect_same(ppcm::model_from_json(ppcm::model_to_json(m)), m);
}

TEST(ModelJson, AxialComplianceIsOptional) {
  json j = ppcm::model_to_json(ppcm::default_model());
  j["discretization"].erase("axial_compliance");
  EXPECT_FALSE(ppcm::model_from_json(j).discretization.axial_compliance);
  j["discretization"]["axial_compliance"] = true;
  j["discretization"]["segments"] = 7;
  const Model m = ppcm::model_from_json(j);
  EXPECT_TRUE(m.discretization.axial_compliance);
  EXPECT_EQ(m.discretization.segments, 7);
  EXPECT_EQ(m.passive_joints_per_limb(), 14);
}

struct BadInput {
  std::string what;
  std::function<void(json&)> change;  // applied to the default model's JSON
  std::string message;                // must appear in the error
};

TEST(ModelJson, BadInputIsRefusedWithKeyPathAndValue) {
  const json strip = ppcm::model_to_json(ppcm::default_model())["links"];
  const std::vector<BadInput> cases = {
      {"negative length in a list", [&](json& j) { j["links"] = {strip, strip, strip}; j["links"][1]["length"] = -0.2; },
       "links[1].length must be > 0 (got -0.2)"},
      {"string for a number", [](json& j) { j["links"]["width"] = "abc"; }, "links.width must be a number (got \"abc\")"},
      {"zero thickness", [](json& j) { j["links"]["thickness"] = 0; }, "links.thickness must be > 0 (got 0)"},
      {"null modulus", [](json& j) { j["links"]["youngs_modulus"] = nullptr; },
       "links.youngs_modulus must be a number (got null)"},
      {"NaN modulus", [](json& j) { j["links"]["youngs_modulus"] = kNaN; }, "links.youngs_modulus must be finite (got nan)"},
      {"two links", [&](json& j) { j["links"] = {strip, strip}; }, "links must be one object for all strips or a list of 3"},
      {"link not an object", [&](json& j) { j["links"] = {strip, 3, strip}; }, "links[1] must be a JSON object (got 3)"},
      {"missing length", [](json& j) { j["links"].erase("length"); }, "missing key 'links.length'"},
      {"missing thickness in a list", [&](json& j) { j["links"] = {strip, strip, strip}; j["links"][2].erase("thickness"); },
       "missing key 'links[2].thickness'"},
      {"typo in a link key", [](json& j) { j["links"]["lenght"] = 0.25; }, "unknown key 'links.lenght'"},
      {"zero rail direction", [](json& j) { j["rails"][0]["direction"] = {0, 0}; },
       "rails[0].direction must be non-zero (got [0, 0])"},
      {"short rail direction", [](json& j) { j["rails"][1]["direction"] = {1}; }, "rails[1].direction must be [x, y] (got [1])"},
      {"infinite rail origin", [](json& j) { j["rails"][2]["origin"] = {0, kInf}; }, "rails[2].origin[1] must be finite (got inf)"},
      {"NaN rail direction", [](json& j) { j["rails"][2]["direction"] = {kNaN, 1}; },
       "rails[2].direction[0] must be finite (got nan)"},
      {"two rails", [](json& j) { j["rails"].erase(2); }, "rails must be a list of 3"},
      {"typo in a rail key", [](json& j) { j["rails"][0]["dir"] = {1, 0}; }, "unknown key 'rails[0].dir'"},
      {"reversed prismatic limits", [](json& j) { j["limits"]["prismatic"] = {0.2, -0.2}; },
       "limits.prismatic must be [min, max] with min < max (got [0.2, -0.2])"},
      {"empty revolute range", [](json& j) { j["limits"]["revolute"] = {1, 1}; },
       "limits.revolute must be [min, max] with min < max (got [1, 1])"},
      {"one revolute limit", [](json& j) { j["limits"]["revolute"] = {1}; }, "limits.revolute must be [min, max] (got [1])"},
      {"missing attachments", [](json& j) { j["platform"].erase("attachments"); }, "missing key 'platform.attachments'"},
      {"attachment of 3 numbers", [](json& j) { j["platform"]["attachments"][2] = {0, 0, 0}; },
       "platform.attachments[2] must be [x, y] (got [0, 0, 0])"},
      {"four clamp angles", [](json& j) { j["platform"]["clamp_angles"] = {0, 0, 0, 0}; },
       "platform.clamp_angles must be a list of 3 numbers (got [0, 0, 0, 0])"},
      {"clamp angle a string", [](json& j) { j["platform"]["clamp_angles"][1] = "x"; },
       "platform.clamp_angles[1] must be a number (got \"x\")"},
      {"platform a number", [](json& j) { j["platform"] = 3; }, "platform must be a JSON object (got 3)"},
      {"negative passive radius", [](json& j) { j["drive"]["passive_radius"] = -0.01; },
       "drive.passive_radius must be > 0 (got -0.01)"},
      {"missing wheel radius", [](json& j) { j["drive"].erase("wheel_radius"); }, "missing key 'drive.wheel_radius'"},
      {"zero segments", [](json& j) { j["discretization"]["segments"] = 0; },
       "discretization.segments must be an integer from 1 to 5000 (got 0)"},
      {"too many segments", [](json& j) { j["discretization"]["segments"] = 5001; },
       "discretization.segments must be an integer from 1 to 5000 (got 5001)"},
      {"fractional segments", [](json& j) { j["discretization"]["segments"] = 2.5; },
       "discretization.segments must be an integer from 1 to 5000 (got 2.5)"},
      {"huge segments", [](json& j) { j["discretization"]["segments"] = 1e12; },
       "discretization.segments must be an integer from 1 to 5000 (got 1e+12)"},
      {"segments a string", [](json& j) { j["discretization"]["segments"] = "20"; },
       "discretization.segments must be an integer from 1 to 5000 (got \"20\")"},
      {"axial compliance a number", [](json& j) { j["discretization"]["axial_compliance"] = 1; },
       "discretization.axial_compliance must be true or false (got 1)"},
      {"typo in an optional key", [](json& j) { j["discretization"]["axial_complaince"] = true; },
       "unknown key 'discretization.axial_complaince'"},
      {"unknown top-level key", [](json& j) { j["link"] = json::object(); }, "unknown key 'link'"},
      {"missing top-level key", [](json& j) { j.erase("drive"); }, "missing key 'drive'"},
      {"not an object", [](json& j) { j = json::array({1, 2}); }, "a model must be a JSON object (got [1, 2])"},
  };
  for (const BadInput& c : cases) {
    SCOPED_TRACE(c.what);
    json j = ppcm::model_to_json(ppcm::default_model());
    c.change(j);
    EXPECT_PRED2(contains, parse_error(j), c.message);
  }
}

TEST(ModelJson, ValidateChecksAnInMemoryModel) {
  const Model good = ppcm::default_model();
  struct Case {
    std::string what;
    std::function<void(Model&)> change;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"zero length of one strip", [](Model& m) { m.strips[2].length = 0; }, "links[2].length must be > 0 (got 0)"},
      {"negative modulus of all strips", [](Model& m) { for (auto& s : m.strips) s.youngs_modulus = -1; },
       "links.youngs_modulus must be > 0 (got -1)"},
      {"infinite width", [](Model& m) { m.strips[0].width = kInf; }, "links[0].width must be finite (got inf)"},
      {"zero rail direction", [](Model& m) { m.rails[1].direction = Eigen::Vector2d::Zero(); },
       "rails[1].direction must be non-zero (got [0, 0])"},
      {"non-unit rail direction", [](Model& m) { m.rails[1].direction = Eigen::Vector2d(2, 0); },
       "rails[1].direction must have unit length (got [2, 0]"},
      {"NaN rail origin", [](Model& m) { m.rails[0].origin.y() = kNaN; }, "rails[0].origin must be finite (got [0, nan])"},
      {"NaN attachment", [](Model& m) { m.attachments[1].x() = kNaN; },
       "platform.attachments[1] must be finite (got [nan, 0])"},
      {"infinite clamp angle", [](Model& m) { m.clamp_angles[2] = -kInf; }, "platform.clamp_angles[2] must be finite (got -inf)"},
      {"empty prismatic range", [](Model& m) { m.prismatic_limits = {0.1, 0.1}; },
       "limits.prismatic must be [min, max] with min < max (got [0.1, 0.1])"},
      {"infinite revolute limit", [](Model& m) { m.revolute_limits.min = -kInf; }, "limits.revolute must be finite (got [-inf, "},
      {"zero wheel radius", [](Model& m) { m.drive.wheel_radius = 0; }, "drive.wheel_radius must be > 0 (got 0)"},
      {"zero segments", [](Model& m) { m.discretization.segments = 0; },
       "discretization.segments must be an integer from 1 to 5000 (got 0)"},
      {"too many segments", [](Model& m) { m.discretization.segments = 5001; },
       "discretization.segments must be an integer from 1 to 5000 (got 5001)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Model m = good;
    c.change(m);
    EXPECT_PRED2(contains, validate_error(m), c.message);
  }
  Model edge = good;
  edge.discretization.segments = 5000;
  EXPECT_NO_THROW(ppcm::validate(edge));
  edge.discretization.segments = 1;
  EXPECT_NO_THROW(ppcm::validate(edge));
}

TEST(ModelJson, LoadsAFileWrittenFromTheTemplate) {
  const std::string path = write_temp("good.json", ppcm::model_to_json(ppcm::default_model()).dump(2));
  expect_same(ppcm::load_model_file(path), ppcm::default_model());
  std::remove(path.c_str());
}

TEST(ModelJson, MissingFileIsRefusedNamingIt) {
  const std::string path = temp_path("does_not_exist.json");
  std::remove(path.c_str());
  const std::string message = error_of([&] { ppcm::load_model_file(path); });
  EXPECT_PRED2(contains, message, "cannot read model file '" + path + "'");
}

TEST(ModelJson, DirectoryIsRefusedNamingIt) {
  const std::string path = ::testing::TempDir();
  EXPECT_PRED2(contains, error_of([&] { ppcm::load_model_file(path); }), "cannot read model file '" + path + "'");
}

TEST(ModelJson, SyntaxErrorIsRefusedNamingTheFile) {
  const std::string path = write_temp("syntax.json", "{\n  \"links\": {\"length\": 0.25,, }\n");
  const std::string message = error_of([&] { ppcm::load_model_file(path); });
  EXPECT_PRED2(contains, message, "model file '" + path + "': invalid JSON");
  EXPECT_PRED2(contains, message, "line 2");
  std::remove(path.c_str());
}

TEST(ModelJson, NumberOverflowInAFileIsRefused) {
  json j = ppcm::model_to_json(ppcm::default_model());
  std::string text = j.dump();
  text.replace(text.find("206000000000.0"), 14, "1e999");
  const std::string path = write_temp("overflow.json", text);
  const std::string message = error_of([&] { ppcm::load_model_file(path); });
  EXPECT_PRED2(contains, message, path);
  EXPECT_PRED2(contains, message, "1e999");
  std::remove(path.c_str());
}

TEST(ModelJson, InvalidModelInAFileNamesTheFileAndTheKey) {
  json j = ppcm::model_to_json(ppcm::default_model());
  j["discretization"]["segments"] = 0;
  const std::string path = write_temp("invalid.json", j.dump(2));
  const std::string message = error_of([&] { ppcm::load_model_file(path); });
  EXPECT_PRED2(contains, message, path);
  EXPECT_PRED2(contains, message, "discretization.segments must be an integer from 1 to 5000 (got 0)");
  std::remove(path.c_str());
}

}  // namespace
