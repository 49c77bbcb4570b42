// Reading JSON input files (models, problem files, duals files): one parser and one set of
// checks, so that every file armopt reads refuses the same mistakes with the same kind of message.
//
// Message style, for every refusal: "SOURCE: KEY: WHAT", e.g.
//   arm.json: links[1].size[0] (link 2): must be positive, got -0.06
//   problem.json: bounds.u[2]: expected [lo, hi] (numbers or null), got a list of 3 entries
//   problem.json: duration.guess: unknown key (known: max, min)
// SOURCE is the file name (or what the caller calls an in-memory document), KEY the path to the
// offending value (members joined by '.', elements as [i], both 0-based) followed by the reader's
// note, if any (" (link 2)"); KEY and its colon are left out for the document as a whole. Values
// quoted in a message are cut to about 60 characters, so that a huge value cannot make a huge line.
// Every refusal is a std::invalid_argument.
#pragma once

#include <cstddef>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace armopt::core {

// A note a reader appends to a key in messages, e.g. "links[1].size" -> " (link 2)": a reader
// counting from 1 where JSON counts from 0. Returns "" for keys it has nothing to say about.
using KeyNote = std::function<std::string(std::string_view key)>;

// The file parsed, refused when it is a directory, cannot be read, is not valid JSON (naming the
// line, column and byte), holds a number beyond a double's range, or gives a key twice in one object
// (nlohmann would keep the last silently; other tools keep the first). `note` annotates keys.
nlohmann::json readJsonFile(const std::string& path, const KeyNote& note = {});
// The same for JSON text in memory; `source` names it in messages.
nlohmann::json parseJsonText(std::string_view text, const std::string& source, const KeyNote& note = {});

// `text` itself when short, else its first characters followed by "...": at most about 60.
std::string cutForMessage(std::string_view text);

// Checks on a parsed document; each returns the value or throws the message of the style above.
// `key` is the path of the value checked ("" for the document itself).
class JsonReader {
 public:
  explicit JsonReader(std::string source, KeyNote note = {});

  const std::string& source() const { return source_; }

  // Paths: member("bounds", "u") == "bounds.u", member("", "u") == "u"; element("u", 2) == "u[2]".
  static std::string member(std::string_view key, std::string_view name);
  static std::string element(std::string_view key, std::size_t index);
  // A value as a message quotes it: "null", "true", "the string \"x\"", "a list of 3 entries",
  // "an object", or the number as written (cut).
  static std::string describe(const nlohmann::json& j);

  [[noreturn]] void fail(std::string_view key, std::string_view what) const;

  const nlohmann::json& object(const nlohmann::json& j, std::string_view key) const;
  // Refuses a member of object `j` (at `key`) not among `known`, naming it and listing the known ones.
  void knownKeys(const nlohmann::json& j, std::string_view key, std::initializer_list<std::string_view> known) const;
  // Member `name` of object `j` (at `key`); refused when absent.
  const nlohmann::json& required(const nlohmann::json& j, std::string_view key, std::string_view name) const;

  double number(const nlohmann::json& j, std::string_view key) const;  // finite (JSON has no NaN or inf)
  double positive(const nlohmann::json& j, std::string_view key) const;
  double nonNegative(const nlohmann::json& j, std::string_view key) const;
  // A number without a fractional part (3 or 3.0) in [min, max].
  long long integer(const nlohmann::json& j, std::string_view key, long long min, long long max) const;
  int positiveInteger(const nlohmann::json& j, std::string_view key, int max = 1'000'000'000) const;
  std::string string(const nlohmann::json& j, std::string_view key) const;
  bool boolean(const nlohmann::json& j, std::string_view key) const;

  const nlohmann::json& array(const nlohmann::json& j, std::string_view key) const;  // any length
  const nlohmann::json& array(const nlohmann::json& j, std::string_view key, std::size_t size) const;
  // A list of `size` finite numbers.
  Eigen::VectorXd vector(const nlohmann::json& j, std::string_view key, std::size_t size) const;

 private:
  std::string source_;
  KeyNote note_;
};

}  // namespace armopt::core
