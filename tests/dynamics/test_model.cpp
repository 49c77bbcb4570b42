// The model file: the example is the default arm, save/load round trips are exact, and every kind
// of bad model is refused with std::invalid_argument naming the problem, the key and the link.
#include "factory.hpp"

#include "armopt/dynamics/model.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <unistd.h>
#include <vector>

namespace {

using namespace armopt::dynamics;
using armopt::test::sourcePath;
using json = nlohmann::json;
namespace fs = std::filesystem;

// A fresh directory under the system's temporary directory, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("armopt_model_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void expectLinkEq(const Link& a, const Link& b, const std::string& where) {
  EXPECT_EQ(a.density, b.density) << where;
  EXPECT_EQ(a.size, b.size) << where;
  EXPECT_EQ(a.axis, b.axis) << where;
  EXPECT_EQ(a.a, b.a) << where;
  EXPECT_EQ(a.b, b.b) << where;
  EXPECT_EQ(a.pin, b.pin) << where;
  EXPECT_EQ(a.pin_given, b.pin_given) << where;
}

void expectModelEq(const Model& a, const Model& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.friction, b.friction);
  ASSERT_EQ(a.links.size(), b.links.size());
  for (std::size_t i = 0; i < a.links.size(); ++i) expectLinkEq(a.links[i], b.links[i], "link " + std::to_string(i + 1));
}

TEST(Model, ExampleFileIsTheDefaultArm) {
  const Model file = loadModel(sourcePath("examples/models/arm3.json"));
  const Model arm = defaultArm();
  expectModelEq(file, arm);
  ASSERT_EQ(arm.nq(), 3);
  EXPECT_EQ(arm.links[0].axis, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(arm.links[1].axis, Eigen::Vector3d::UnitX());
  EXPECT_EQ(arm.links[2].axis, Eigen::Vector3d::UnitX());
  for (const auto& l : arm.links) {
    EXPECT_FALSE(l.pin_given);
    EXPECT_EQ(l.pin, l.a);  // the pin defaults to a
  }
  // docs/formats.md's mass properties: m = density dx dy dz, J = m/12 diag(dy^2+dz^2, ...).
  EXPECT_DOUBLE_EQ(arm.links[0].mass(), 2700.0 * 0.3 * 0.3 * 1.0);
  EXPECT_DOUBLE_EQ(arm.links[1].inertiaDiagonal().x(), 2700.0 * 0.06 * 0.5 * 0.06 / 12.0 * (0.25 + 0.0036));
  EXPECT_EQ(arm.frictionOf(2), 0.2);
  EXPECT_FALSE(arm.frictionPerJoint());
}

TEST(Model, ArmPinsFileLoads) {
  const Model m = loadModel(sourcePath("tests/data/arm3_pins.json"));
  ASSERT_EQ(m.nq(), 3);
  EXPECT_FALSE(m.links[0].pin_given);
  EXPECT_TRUE(m.links[1].pin_given);
  EXPECT_EQ(m.links[1].pin, Eigen::Vector3d(0.25, 0.0, 0.5));
  EXPECT_EQ(m.links[2].pin, Eigen::Vector3d(0.0, 0.25, 0.0));
}

TEST(Model, SaveLoadRoundTripIsExact) {
  TempDir dir;
  std::mt19937 rng(3);
  std::vector<Model> models;
  for (const auto& nm : armopt::test::namedModels(5)) models.push_back(nm.model);
  for (int k = 0; k < 40; ++k) models.push_back(armopt::test::randomModel(1 + k % 6, rng));
  for (std::size_t k = 0; k < models.size(); ++k) {
    SCOPED_TRACE("model " + std::to_string(k) + " (" + models[k].name + ")");
    const std::string path = dir.file("m" + std::to_string(k) + ".json");
    saveModel(models[k], path);
    const Model back = loadModel(path);
    expectModelEq(back, models[k]);
    // Saved again, byte for byte the same file (a fixed point: no drift from renormalizing).
    const std::string path2 = dir.file("m" + std::to_string(k) + "b.json");
    saveModel(back, path2);
    EXPECT_EQ(readText(path), readText(path2));
    // The pin is saved only when the model named one.
    const json j = json::parse(readText(path));
    for (std::size_t i = 0; i < models[k].links.size(); ++i)
      EXPECT_EQ(j["links"][i].contains("pin"), models[k].links[i].pin_given) << "link " << i + 1;
    // Friction keeps its form: one number, or one per joint.
    EXPECT_EQ(j["friction"].is_array(), models[k].frictionPerJoint());
  }
  // No temporary files are left beside the saved ones.
  for (const auto& e : fs::directory_iterator(fs::path(dir.file("")))) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
  }
}

TEST(Model, AxesAreNormalizedOnLoadAndSavedNormalized) {
  TempDir dir;
  json j = json::parse(readText(sourcePath("examples/models/arm3.json")));
  j["links"][0]["axis"] = {0, 0, 2.5};
  j["links"][1]["axis"] = {3, 4, 0};
  j["links"][2]["axis"] = {-1e-3, 0, 0};
  // A pin on the (scaled) axis line is still on the line.
  j["links"][1]["pin"] = {0.2 + 0.3, 0.4, 0.5};
  const Model m = modelFromJson(j, "scaled");
  EXPECT_EQ(m.links[0].axis, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(m.links[1].axis, Eigen::Vector3d(0.6, 0.8, 0));  // 3/5 and 4/5, correctly rounded
  EXPECT_EQ(m.links[2].axis, Eigen::Vector3d(-1, 0, 0));
  const std::string path = dir.file("scaled.json");
  saveModel(m, path);
  const json saved = json::parse(readText(path));
  EXPECT_EQ(saved["links"][0]["axis"], json({0.0, 0.0, 1.0}));
  EXPECT_EQ(saved["links"][1]["axis"], json({0.6, 0.8, 0.0}));
  EXPECT_EQ(saved["links"][2]["axis"], json({-1.0, 0.0, 0.0}));
  // A random direction: normalized to rounding.
  j["links"][1]["axis"] = {0.3, -1.7, 2.9};
  j["links"][1].erase("pin");
  const Model r = modelFromJson(j, "random axis");
  EXPECT_NEAR(r.links[1].axis.norm(), 1.0, 2e-16);
  EXPECT_LE((r.links[1].axis - Eigen::Vector3d(0.3, -1.7, 2.9).normalized()).norm(), 4e-16);
}

TEST(Model, AxesOfAnyMagnitudeAreNormalized) {
  // Squaring 1e200 overflows and squaring 1e-200 underflows: the axis is scaled before its norm.
  json j = json::parse(readText(sourcePath("examples/models/arm3.json")));
  j["links"][1].erase("pin");
  auto axisOf = [&j](const Eigen::Vector3d& given) {
    j["links"][1]["axis"] = {given.x(), given.y(), given.z()};
    return modelFromJson(j, "axis").links[1].axis;
  };
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> cases = {
      {{1e200, 0, 0}, {1, 0, 0}},
      {{0, -1e-200, 0}, {0, -1, 0}},
      {{3e200, 4e200, 0}, {0.6, 0.8, 0}},
      {{0, 3e-300, 4e-300}, {0, 0.6, 0.8}},
      {{1.7e308, 0, 1.7e308}, Eigen::Vector3d(1, 0, 1).normalized()},
      {{5e-324, 0, 0}, {1, 0, 0}},  // the smallest subnormal
  };
  for (const auto& [given, unit] : cases) {
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    ASSERT_NO_THROW(axis = axisOf(given)) << given.transpose();
    EXPECT_LE((axis - unit).norm(), 2e-16) << given.transpose();
  }
  // Scaled by a power of two the direction is the same bit for bit, whatever the magnitude.
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(3, 4, 0), Eigen::Vector3d(0.3, -1.7, 2.9)}) {
    const Eigen::Vector3d plain = axisOf(d);
    for (int p : {-1000, -700, -3, 5, 700, 1000}) EXPECT_EQ(axisOf(std::ldexp(1.0, p) * d), plain) << "2^" << p;
  }
}

// ---- refusals ----

// The default arm as JSON, to be spoiled one key at a time.
json goodJson() { return json::parse(readText(sourcePath("examples/models/arm3.json"))); }

struct Bad {
  std::string what;
  std::function<void(json&)> spoil;
  std::vector<std::string> message_has;  // all must appear in the message
};

void expectRefused(const std::function<void()>& f, const std::vector<std::string>& message_has, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << what << ": accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    for (const auto& s : message_has) EXPECT_NE(msg.find(s), std::string::npos) << what << ": '" << s << "' not in: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": refused with a " << typeid(e).name() << " instead of std::invalid_argument: " << e.what();
  }
}

TEST(Model, GoodJsonIsAccepted) {
  // The baseline of the refusal tests below: unspoiled, the JSON loads.
  EXPECT_NO_THROW(modelFromJson(goodJson(), "good"));
}

TEST(Model, BadModelsAreRefusedNamingKeyAndLink) {
  auto link2 = [](const std::string& key, json value) {
    return [key, value](json& j) { j["links"][1][key] = value; };
  };
  auto erase2 = [](const std::string& key) { return [key](json& j) { j["links"][1].erase(key); }; };
  const std::vector<Bad> bads = {
      {"not an object", [](json& j) { j = json::array({1, 2}); }, {"src", "object"}},
      {"unknown top-level key", [](json& j) { j["gravityy"] = 9.81; }, {"src", "unknown key", "gravityy"}},
      {"unknown link key", link2("mass", 3.0), {"unknown key", "mass", "link 2"}},
      {"missing links", [](json& j) { j.erase("links"); }, {"links", "missing"}},
      {"empty links", [](json& j) { j["links"] = json::array(); }, {"links"}},
      {"links not an array", [](json& j) { j["links"] = 3; }, {"links"}},
      {"link not an object", [](json& j) { j["links"][1] = 5; }, {"links[1]", "link 2", "object"}},
      {"missing density", erase2("density"), {"missing", "density", "link 2"}},
      {"missing size", erase2("size"), {"missing", "size", "link 2"}},
      {"missing axis", erase2("axis"), {"missing", "axis", "link 2"}},
      {"missing a", erase2("a"), {"missing", ".a", "link 2"}},
      {"missing b", erase2("b"), {"missing", ".b", "link 2"}},
      {"density not a number", link2("density", "heavy"), {"density", "link 2", "number"}},
      {"density a boolean", link2("density", true), {"density", "link 2", "number"}},
      {"size entry not a number", link2("size", json({0.1, "x", 0.1})), {"links[1].size[1]", "link 2", "number"}},
      {"size null", link2("size", nullptr), {"size", "link 2"}},
      {"size too short", link2("size", json({0.1, 0.1})), {"size", "link 2", "3"}},
      {"size too long", link2("size", json({0.1, 0.1, 0.1, 0.1})), {"size", "link 2", "3"}},
      {"size a number", link2("size", 0.1), {"size", "link 2"}},
      {"a too long", link2("a", json({0, 0, 0, 0})), {".a", "link 2", "3"}},
      {"b too short", link2("b", json({0})), {".b", "link 2", "3"}},
      {"axis too short", link2("axis", json({1, 0})), {"axis", "link 2", "3"}},
      {"pin too short", link2("pin", json({0.2, 0})), {"pin", "link 2", "3"}},
      {"pin not numbers", link2("pin", json({"a", "b", "c"})), {"pin", "link 2", "number"}},
      {"zero size", link2("size", json({0.06, 0.0, 0.06})), {"size", "link 2", "positive"}},
      {"negative size", link2("size", json({0.06, 0.5, -0.06})), {"size", "link 2", "positive"}},
      {"zero density", link2("density", 0.0), {"density", "link 2", "positive"}},
      {"negative density", link2("density", -2700.0), {"density", "link 2", "positive"}},
      {"zero axis", link2("axis", json({0, 0, 0})), {"axis", "link 2", "non-zero"}},
      {"friction wrong length", [](json& j) { j["friction"] = {0.1, 0.2}; }, {"friction", "3", "2"}},
      {"friction not a number", [](json& j) { j["friction"] = "sticky"; }, {"friction", "number"}},
      {"friction entry not a number", [](json& j) { j["friction"] = json({0.1, "x", 0.2}); }, {"friction[1]", "number"}},
      {"negative friction", [](json& j) { j["friction"] = -0.2; }, {"friction", ">= 0"}},
      {"negative friction entry", [](json& j) { j["friction"] = {0.1, 0.2, -0.3}; }, {"friction[2]", "joint 3", ">= 0"}},
      {"gravity not a number", [](json& j) { j["gravity"] = "down"; }, {"gravity", "number"}},
      // docs/formats.md: no default for gravity or friction (a forgotten key would simulate another arm).
      {"missing gravity", [](json& j) { j.erase("gravity"); }, {"src: gravity: missing"}},
      {"missing friction", [](json& j) { j.erase("friction"); }, {"src: friction: missing"}},
      {"name null", [](json& j) { j["name"] = nullptr; }, {"name", "string"}},
      {"name not a string", [](json& j) { j["name"] = 5; }, {"name", "string"}},
      {"pin off the axis line by 2e-9", link2("pin", json({0.25, 2e-9, 0.5})), {"pin", "link 2", "axis", "1e-9"}},
      {"pin off the axis line by 1 cm", link2("pin", json({0.2, 0.01, 0.5})), {"pin", "link 2", "axis"}},
      {"unknown key in link 3", [](json& j) { j["links"][2]["color"] = "red"; }, {"color", "link 3"}},
      {"bad density in link 1", [](json& j) { j["links"][0]["density"] = -1; }, {"density", "link 1"}},
  };
  for (const auto& bad : bads) {
    json j = goodJson();
    bad.spoil(j);
    expectRefused([&] { modelFromJson(j, "src"); }, bad.message_has, bad.what);
  }
}

TEST(Model, PinTolerance) {
  // docs/formats.md: a pin farther than 1e-9 m from the axis line through a is refused. Link 2 is about
  // x through a = (0.2, 0, 0.5); an offset of 1e-10 m perpendicular to it is accepted (and kept as
  // given), 2e-9 m refused. The rounding of pin - a (~1e-17 m) is far below both.
  json j = goodJson();
  j["links"][1]["pin"] = {0.27, 1e-10, 0.5};
  Model m;
  ASSERT_NO_THROW(m = modelFromJson(j, "pin"));
  EXPECT_EQ(m.links[1].pin, Eigen::Vector3d(0.27, 1e-10, 0.5));
  j["links"][1]["pin"] = {0.27, 0.0, 0.5 - 2e-9};
  expectRefused([&] { modelFromJson(j, "pin"); }, {"pin", "link 2"}, "pin 2e-9 off along z");
  // A general axis: pins at a + s axis are accepted, and an offset perpendicular to the axis is
  // judged by its length.
  std::mt19937 rng(11);
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d axis = armopt::test::randomUnitVector(rng), a = armopt::test::uniformVector(rng, -1, 1);
    const Eigen::Vector3d perp = axis.cross(armopt::test::randomUnitVector(rng)).normalized();
    const double s = armopt::test::uniform(rng, -1, 1);
    auto withPin = [&](const Eigen::Vector3d& pin) {
      json jj = goodJson();
      jj["links"][2]["axis"] = {axis.x(), axis.y(), axis.z()};
      jj["links"][2]["a"] = {a.x(), a.y(), a.z()};
      jj["links"][2]["pin"] = {pin.x(), pin.y(), pin.z()};
      return jj;
    };
    EXPECT_NO_THROW(modelFromJson(withPin(a + s * axis), "on"));
    EXPECT_NO_THROW(modelFromJson(withPin(a + s * axis + 1e-10 * perp), "1e-10 off"));
    expectRefused([&] { modelFromJson(withPin(a + s * axis + 2e-9 * perp), "2e-9 off"); }, {"pin", "link 3"},
                  "general axis, 2e-9 off");
  }
}

TEST(Model, FileErrors) {
  TempDir dir;
  expectRefused([&] { loadModel(dir.file("does_not_exist.json")); }, {"does_not_exist.json"}, "missing file");
  const std::string broken = dir.file("broken.json");
  writeText(broken, "{\"name\": \"arm\", \"links\": [\n");
  expectRefused([&] { loadModel(broken); }, {"broken.json", "JSON"}, "truncated JSON");
  const std::string empty = dir.file("empty.json");
  writeText(empty, "");
  expectRefused([&] { loadModel(empty); }, {"empty.json"}, "empty file");
  // JSON has no NaN or Inf; a number too large for a double (1e999) is refused, naming the key.
  std::string text = readText(sourcePath("examples/models/arm3.json"));
  const std::string good_density = "\"density\": 2700.0, \"size\": [0.06";
  ASSERT_NE(text.find(good_density), std::string::npos);
  text.replace(text.find(good_density), good_density.size(), "\"density\": 1e999, \"size\": [0.06");
  const std::string huge = dir.file("huge.json");
  writeText(huge, text);
  expectRefused([&] { loadModel(huge); }, {"huge.json", "links[1].density", "link 2", "finite"}, "1e999");
  const std::string huge_entry = dir.file("huge_entry.json");
  const std::string huge_density = "\"density\": 1e999, \"size\": [0.06";
  writeText(huge_entry, std::string(text).replace(text.find(huge_density), huge_density.size(),
                                                  "\"density\": 2700, \"size\": [-1e999"));
  expectRefused([&] { loadModel(huge_entry); }, {"huge_entry.json", "links[1].size[0]", "link 2"}, "-1e999 in an array");
  const std::string nan = dir.file("nan.json");
  writeText(nan, std::string(text).replace(text.find("1e999"), 5, "NaN"));
  expectRefused([&] { loadModel(nan); }, {"nan.json", "JSON"}, "NaN");
  // A key given twice is refused (nlohmann would keep the last one silently), naming it and the link.
  std::string twice = readText(sourcePath("examples/models/arm3.json"));
  twice.replace(twice.find(good_density), good_density.size(), "\"density\": -5, \"density\": 2700.0, \"size\": [0.06");
  const std::string dup = dir.file("dup.json");
  writeText(dup, twice);
  expectRefused([&] { loadModel(dup); }, {"dup.json: links[1].density (link 2): duplicate key"}, "duplicate density");
  expectRefused([&] { loadModel(dir.file("")); }, {"is a directory"}, "a directory");
  // The message of a good file that is not a model names the file.
  const std::string list = dir.file("list.json");
  writeText(list, "[1, 2, 3]");
  expectRefused([&] { loadModel(list); }, {"list.json", "object"}, "array");
}

TEST(Model, ValidateRefusesBadModelsBuiltInCode) {
  auto refused = [](const std::function<void(Model&)>& spoil, const std::vector<std::string>& has, const std::string& what) {
    Model m = defaultArm();
    spoil(m);
    expectRefused([&] { m.validate(); }, has, what);
  };
  EXPECT_NO_THROW(defaultArm().validate());
  refused([](Model& m) { m.links.clear(); }, {"links"}, "no links");
  refused([](Model& m) { m.links[1].axis = Eigen::Vector3d(1, 1, 0); }, {"axis", "link 2"}, "non-unit axis");
  refused([](Model& m) { m.links[2].density = std::nan(""); }, {"density", "link 3"}, "NaN density");
  refused([](Model& m) { m.links[1].b.y() = std::numeric_limits<double>::infinity(); }, {".b", "link 2"}, "inf b");
  refused([](Model& m) { m.links[1].pin = Eigen::Vector3d(0.2, 0.1, 0.5); }, {"pin", "link 2"}, "pin off axis");
  refused([](Model& m) { m.friction = {0.1, 0.2}; }, {"friction"}, "friction length");
  refused([](Model& m) { m.friction = {std::nan("")}; }, {"friction"}, "NaN friction");
  refused([](Model& m) { m.gravity = std::numeric_limits<double>::infinity(); }, {"gravity"}, "inf gravity");
  // Magnitude limits (docs/formats.md, Limits): the limit itself passes, the next double does not.
  const double inf = std::numeric_limits<double>::infinity();
  auto accepted = [](const std::function<void(Model&)>& edit) {
    Model m = defaultArm();
    edit(m);
    EXPECT_NO_THROW(m.validate());
  };
  accepted([](Model& m) { m.gravity = -1e3; });
  refused([&](Model& m) { m.gravity = std::nextafter(1e3, inf); }, {"gravity", "1000.0 m/s^2"}, "gravity");
  refused([](Model& m) { m.gravity = 1e30; }, {"gravity", "1e+30"}, "gravity 1e30");
  accepted([](Model& m) { m.friction = {1e4}; });
  refused([&](Model& m) { m.friction = {0.1, 0.2, std::nextafter(1e4, inf)}; }, {"friction[2] (joint 3)", "10000.0"},
          "friction");
  accepted([](Model& m) { m.links[0].density = 1e5; });
  refused([&](Model& m) { m.links[0].density = std::nextafter(1e5, inf); }, {"density", "link 1", "100000.0"},
          "density");
  accepted([](Model& m) { m.links[2].size.x() = 100.0; m.links[1].a.z() = -100.0; m.links[1].pin = m.links[1].a; });
  refused([&](Model& m) { m.links[2].size.x() = std::nextafter(100.0, inf); }, {"size[0]", "link 3", "100.0 m"},
          "size");
  refused([&](Model& m) { m.links[1].b.y() = std::nextafter(-100.0, -inf); }, {"b[1]", "link 2"}, "b");
  // saveModel validates first and writes nothing for a bad model.
  TempDir dir;
  Model bad = defaultArm();
  bad.links[0].size.x() = -1;
  EXPECT_THROW(saveModel(bad, dir.file("bad.json")), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir.file("bad.json")));
}

}  // namespace
