// The one reader of JSON input files: what it refuses while parsing (a directory, a missing file,
// bad JSON, numbers beyond a double, a key given twice at any depth), the checks on values, and
// the message style "SOURCE: KEY: WHAT" with quoted values cut short.
#include "armopt/core/json_reader.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

using armopt::core::cutForMessage;
using armopt::core::JsonReader;
using armopt::core::parseJsonText;
using armopt::core::readJsonFile;
using json = nlohmann::json;
namespace fs = std::filesystem;

// The message of the std::invalid_argument `f` throws ("" and a test failure when it throws none).
std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted";
  return "";
}

void expectHas(const std::string& msg, const std::vector<std::string>& parts) {
  for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

std::string parseRefusal(const std::string& text) {
  return refusal([&] { parseJsonText(text, "doc.json"); });
}

std::string linkNote(std::string_view key) { return key.starts_with("links[1]") ? " (link 2)" : ""; }

class JsonTempDir {
 public:
  JsonTempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() / ("armopt_json_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~JsonTempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name, const std::string& text) const {
    const std::string p = (path_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

TEST(JsonReader, DuplicateKeysAreRefusedAtEveryDepthNamingTheKey) {
  expectHas(parseRefusal(R"({"density": -5, "density": 2700})"), {"doc.json: density: duplicate key"});
  expectHas(parseRefusal(R"({"bounds": {"u": 1, "q": 2, "u": 3}})"), {"doc.json: bounds.u: duplicate key"});
  expectHas(parseRefusal(R"({"links": [{"d": 1}, {"d": 1, "s": 2, "d": 2}]})"), {"doc.json: links[1].d: duplicate"});
  expectHas(parseRefusal(R"([[0, {"k": {"m": [1, {"z": 0, "y": [], "z": 1}]}}]])"), {"doc.json: [0][1].k.m[1].z: duplicate"});
  // A value that is itself an object or a list before the second key.
  expectHas(parseRefusal(R"({"a": {"b": [1, {"c": 2}]}, "a": 0})"), {"doc.json: a: duplicate"});
  // The reader's note follows the key, as in every other message.
  const std::string msg = refusal([] { parseJsonText(R"({"links": [{}, {"size": 1, "size": 2}]})", "m.json", linkNote); });
  expectHas(msg, {"m.json: links[1].size (link 2): duplicate key"});
}

TEST(JsonReader, TheSameKeyInDifferentObjectsIsFine) {
  EXPECT_NO_THROW(parseJsonText(R"({"a": {"x": 1}, "b": {"x": 2}, "x": {"x": {"x": 3}}})", "doc"));
  EXPECT_NO_THROW(parseJsonText(R"([{"x": 1}, {"x": 2}, [{"x": 3}]])", "doc"));
  const json j = parseJsonText(R"({"links": [{"d": 1}, {"d": 2}], "n": null})", "doc");
  EXPECT_EQ(j["links"][1]["d"], 2);
  EXPECT_TRUE(j["n"].is_null());
}

TEST(JsonReader, FilesThatCannotBeReadAreRefusedNamingThem) {
  JsonTempDir dir;
  EXPECT_EQ(refusal([&] { readJsonFile(dir.path()); }), dir.path() + ": is a directory");
  const std::string missing = dir.path() + "/nope.json";
  EXPECT_EQ(refusal([&] { readJsonFile(missing); }), missing + ": no such file");
  const std::string good = dir.file("good.json", R"({"a": [1, 2.5]})");
  EXPECT_EQ(readJsonFile(good)["a"][1], 2.5);
  if (::geteuid() != 0) {  // root reads anything
    const std::string locked = dir.file("locked.json", "{}");
    fs::permissions(locked, fs::perms::none);
    expectHas(refusal([&] { readJsonFile(locked); }), {locked + ": cannot be opened"});
  }
}

TEST(JsonReader, BadJsonIsRefusedWithItsPosition) {
  expectHas(parseRefusal(""), {"doc.json: not valid JSON at line 1, column 1 (byte 1)", "unexpected end of input"});
  expectHas(parseRefusal("{\"a\": 1,\n \"b\": }"),
            {"doc.json: b: not valid JSON at line 2, column 7 (byte 16)", "unexpected '}'"});
  // Between members the enclosing object is named (here the document itself).
  expectHas(parseRefusal(R"({"a": 1, b: 2})"), {"doc.json: not valid JSON at line 1, column 10", "invalid literal"});
  expectHas(parseRefusal(R"({"a": {"b": [1, NaN]}})"), {"doc.json: a.b[1]: not valid JSON at line 1, column 17", "invalid literal"});
  expectHas(parseRefusal("{} {}"), {"doc.json: not valid JSON", "expected end of input"});
  // No NaN or inf in JSON: a number beyond a double is refused where it stands.
  expectHas(parseRefusal(R"({"links": [{}, {"density": 1e999}]})"),
            {"doc.json: links[1].density: number overflow parsing '1e999'", "finite"});
  expectHas(parseRefusal("[-1e999]"), {"doc.json: [0]: number overflow"});
  // The message does not start with nlohmann's exception name.
  EXPECT_EQ(parseRefusal("[").find("[json.exception"), std::string::npos);
}

TEST(JsonReader, HugeValuesAreCutInMessages) {
  const std::string digits(2'000'000, '7');
  for (const std::string& text : {R"({"a": )" + digits + "}", R"({"a": 1)" + digits + "x}",
                                  R"({"a": ")" + digits, R"({")" + digits + R"(": 1, ")" + digits + R"(": 2})"}) {
    const std::string msg = parseRefusal(text);
    EXPECT_LT(msg.size(), 300u) << msg.substr(0, 400);
    expectHas(msg, {"doc.json: "});
  }
  const JsonReader r("doc.json");
  const std::string big_string(1'000'000, 'x');
  for (const json& j : {json(big_string), json(std::vector<int>(1'000'000, 1))}) {
    const std::string msg = refusal([&] { r.number(j, "k"); });
    EXPECT_LT(msg.size(), 120u) << msg.substr(0, 200);
    expectHas(msg, {"doc.json: k: expected a number, got "});
  }
  expectHas(refusal([&] { r.number(json(std::vector<int>(1'000'000, 1)), "k"); }), {"a list of 1000000 entries"});
  json unknown = json::object();
  unknown[big_string] = 1;
  const std::string msg = refusal([&] { r.knownKeys(unknown, "cost", {"effort"}); });
  EXPECT_LT(msg.size(), 160u);
  expectHas(msg, {"doc.json: cost.xxx", "unknown key (known: effort)"});
}

TEST(JsonReader, CutForMessage) {
  EXPECT_EQ(cutForMessage("short"), "short");
  const std::string sixty(60, 'a');
  EXPECT_EQ(cutForMessage(sixty), sixty);
  const std::string cut = cutForMessage(std::string(61, 'a'));
  EXPECT_LE(cut.size(), 60u);
  EXPECT_EQ(cut.substr(cut.size() - 4), " ...");
  // Not in the middle of a UTF-8 character (each "é" is two bytes).
  std::string accents;
  for (int i = 0; i < 40; ++i) accents += "é";
  const std::string c = cutForMessage(accents);
  EXPECT_EQ(c.substr(0, c.size() - 4).size() % 2, 0u) << c;
}

TEST(JsonReader, MessageStyleIsSourceKeyWhat) {
  const JsonReader r("arm.json", linkNote);
  EXPECT_EQ(r.source(), "arm.json");
  EXPECT_EQ(refusal([&] { r.fail("links[1].size[0]", "must be positive"); }),
            "arm.json: links[1].size[0] (link 2): must be positive");
  EXPECT_EQ(refusal([&] { r.fail("bounds.u[2]", "too wide"); }), "arm.json: bounds.u[2]: too wide");
  EXPECT_EQ(refusal([&] { r.fail("", "expected an object"); }), "arm.json: expected an object");
  EXPECT_EQ(JsonReader::member("", "u"), "u");
  EXPECT_EQ(JsonReader::member("bounds", "u"), "bounds.u");
  EXPECT_EQ(JsonReader::element("bounds.u", 2), "bounds.u[2]");
  const json j = json::parse(R"({"min": 1, "max": 2, "guess": 3})");
  EXPECT_EQ(refusal([&] { r.knownKeys(j, "duration", {"min", "max"}); }),
            "arm.json: duration.guess: unknown key (known: min, max)");
  EXPECT_EQ(refusal([&] { r.knownKeys(j, "", {"min", "max"}); }), "arm.json: guess: unknown key (known: min, max)");
  EXPECT_EQ(refusal([&] { r.required(j, "duration", "mid"); }), "arm.json: duration.mid: missing (required)");
  EXPECT_EQ(&r.required(j, "duration", "max"), &j["max"]);
  EXPECT_EQ(refusal([&] { r.object(json::array({1, 2}), ""); }), "arm.json: expected an object, got a list of 2 entries");
  EXPECT_EQ(refusal([&] { r.positive(json(-0.06), "links[1].size[0]"); }),
            "arm.json: links[1].size[0] (link 2): must be positive, got -0.06");
}

TEST(JsonReader, ValueChecks) {
  const JsonReader r("f");
  EXPECT_EQ(JsonReader::describe(json(nullptr)), "null");
  EXPECT_EQ(JsonReader::describe(json(true)), "true");
  EXPECT_EQ(JsonReader::describe(json("x")), "the string \"x\"");
  EXPECT_EQ(JsonReader::describe(json::array({1})), "a list of 1 entry");
  EXPECT_EQ(JsonReader::describe(json::object()), "an object");
  EXPECT_EQ(JsonReader::describe(json(0.1)), "0.1");

  EXPECT_EQ(r.number(json(-2.5), "k"), -2.5);
  for (const json& bad : {json(true), json("1"), json(nullptr), json::array({1})})
    expectHas(refusal([&] { r.number(bad, "k"); }), {"f: k: expected a number"});
  // Only a json built in code can hold these; a parsed one never does.
  expectHas(refusal([&] { r.number(json(std::numeric_limits<double>::infinity()), "k"); }), {"f: k: must be finite"});
  expectHas(refusal([&] { r.positive(json(0), "k"); }), {"f: k: must be positive, got 0"});
  EXPECT_EQ(r.nonNegative(json(0), "k"), 0.0);
  expectHas(refusal([&] { r.nonNegative(json(-1e-300), "k"); }), {"f: k: must be >= 0, got -1e-300"});

  EXPECT_EQ(r.integer(json(3), "k", 0, 10), 3);
  EXPECT_EQ(r.integer(json(3.0), "k", 0, 10), 3);
  expectHas(refusal([&] { r.integer(json(2.5), "k", 0, 10); }), {"f: k: expected an integer, got 2.5"});
  expectHas(refusal([&] { r.integer(json(11), "k", 0, 10); }), {"f: k: expected an integer from 0 to 10, got 11"});
  expectHas(refusal([&] { r.integer(json(1e300), "k", 0, 10); }), {"from 0 to 10"});
  expectHas(refusal([&] { r.positiveInteger(json(0), "k"); }), {"f: k: expected an integer from 1 to"});
  EXPECT_EQ(r.positiveInteger(json(100000), "k", 100000), 100000);

  EXPECT_EQ(r.string(json("s"), "k"), "s");
  expectHas(refusal([&] { r.string(json(5), "k"); }), {"f: k: expected a string, got 5"});
  EXPECT_TRUE(r.boolean(json(true), "k"));
  expectHas(refusal([&] { r.boolean(json(1), "k"); }), {"f: k: expected true or false, got 1"});

  EXPECT_EQ(r.vector(json::array({1, 2, 3}), "v", 3), Eigen::Vector3d(1, 2, 3));
  expectHas(refusal([&] { r.vector(json::array({1, 2}), "v", 3); }), {"f: v: expected a list of 3 entries, got a list of 2 entries"});
  expectHas(refusal([&] { r.vector(json::array({1, nullptr, 3}), "v", 3); }), {"f: v[1]: expected a number, got null"});
  expectHas(refusal([&] { r.array(json(3), "v"); }), {"f: v: expected a list, got 3"});
  EXPECT_EQ(r.array(json::array(), "v").size(), 0u);
}

}  // namespace
