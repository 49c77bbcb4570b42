#include "armopt/core/json_reader.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <unordered_set>
#include <utility>
#include <vector>

namespace armopt::core {
namespace {

using json = nlohmann::json;

constexpr std::size_t kMaxEcho = 60;
// A bound on any text taken from nlohmann's own messages, in case a token escapes cutQuotedToken.
constexpr std::size_t kMaxDetail = 300;

// The document as text; invalid UTF-8 (possible in a json built in code) is replaced rather than
// thrown on, since the text only goes into a message.
std::string dumpForMessage(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

// "[json.exception.parse_error.101] parse error ..." -> "parse error ...": the prefix means nothing to a user.
std::string withoutExceptionName(const std::string& what) {
  if (what.rfind("[json.exception.", 0) == 0) {
    const auto close = what.find("] ");
    if (close != std::string::npos) return what.substr(close + 2);
  }
  return what;
}

// nlohmann quotes the offending token whole ("last read: '<token>'; expected ..." and
// "number overflow parsing '<token>'"): a 2-million-digit number would make a 2 MB message.
std::string cutQuotedToken(const std::string& msg, std::string_view opener) {
  std::string out = msg;
  const auto open = msg.find(opener);
  if (open != std::string::npos) {
    const std::size_t begin = open + opener.size();
    auto end = msg.rfind("'; expected ");
    if (end == std::string::npos || end < begin) end = msg.rfind('\'');
    if (end != std::string::npos && end >= begin)
      out = msg.substr(0, begin) + cutForMessage(std::string_view(msg).substr(begin, end - begin)) + msg.substr(end);
  }
  if (out.size() > kMaxDetail) out = out.substr(0, kMaxDetail) + " ...";
  return out;
}

// Follows the parser through the document, for two things the parsed value cannot tell: a key
// given twice in one object (the parser would keep the last one silently), and the key path an
// error of the parser itself is at (e.g. 1e999 at links[1].density).
class PathTracker {
 public:
  explicit PathTracker(const JsonReader& reader) : reader_(reader) {}

  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        valueStarts();
        levels_.emplace_back().array = false;
        break;
      case json::parse_event_t::array_start:
        valueStarts();
        levels_.emplace_back().array = true;
        break;
      case json::parse_event_t::key: {
        Level& level = levels_.back();
        level.key = parsed.get<std::string>();
        level.reading_value = true;
        if (!level.keys.insert(level.key).second)
          reader_.fail(path(), "duplicate key: given twice in one object (which one counts would be a guess)");
        break;
      }
      case json::parse_event_t::value:
        valueStarts();
        valueEnds();
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        levels_.pop_back();
        valueEnds();
        break;
    }
    return true;
  }

  // The value being read: exact inside an array or after a key, the enclosing object between members.
  std::string path() const {
    std::string p;
    for (std::size_t k = 0; k < levels_.size(); ++k) {
      const Level& level = levels_[k];
      const bool innermost = k + 1 == levels_.size();
      if (level.array)
        // Innermost, the element being read has not been counted yet (its value event is what failed).
        p = JsonReader::element(p, static_cast<std::size_t>(level.index + (innermost ? 1 : 0)));
      else if (level.reading_value)
        p = JsonReader::member(p, cutForMessage(level.key));
    }
    return p;
  }

 private:
  struct Level {
    bool array = false;
    long long index = -1;                  // arrays: the element being read
    std::string key;                       // objects: the member being read
    bool reading_value = false;            // objects: between the key and the end of its value
    std::unordered_set<std::string> keys;  // objects: the keys given so far
  };

  void valueStarts() {
    if (!levels_.empty() && levels_.back().array) ++levels_.back().index;
  }
  void valueEnds() {
    if (!levels_.empty() && !levels_.back().array) levels_.back().reading_value = false;
  }

  const JsonReader& reader_;
  std::vector<Level> levels_;
};

}  // namespace

std::string cutForMessage(std::string_view text) {
  if (text.size() <= kMaxEcho) return std::string(text);
  std::size_t cut = kMaxEcho - 4;
  // Not inside a UTF-8 sequence, so that the message stays valid UTF-8.
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  return std::string(text.substr(0, cut)) + " ...";
}

json parseJsonText(std::string_view text, const std::string& source, const KeyNote& note) {
  const JsonReader reader(source, note);
  PathTracker tracker(reader);
  try {
    return json::parse(text.data(), text.data() + text.size(), std::ref(tracker));
  } catch (const json::parse_error& e) {
    // "parse error at line 1, column 12: syntax error ..." -> the position, then the detail.
    std::string detail = withoutExceptionName(e.what());
    std::string position = "byte " + std::to_string(e.byte);
    constexpr std::string_view kAt = "parse error at ";
    const auto colon = detail.find(": ");
    if (detail.rfind(kAt, 0) == 0 && colon != std::string::npos) {
      position = detail.substr(kAt.size(), colon - kAt.size()) + " (byte " + std::to_string(e.byte) + ")";
      detail = detail.substr(colon + 2);
    }
    reader.fail(tracker.path(), "not valid JSON at " + position + ": " + cutQuotedToken(detail, "last read: '"));
  } catch (const json::out_of_range& e) {
    // nlohmann's only range error while parsing: a number beyond a double (1e999).
    reader.fail(tracker.path(), cutQuotedToken(withoutExceptionName(e.what()), "parsing '") +
                                    " (numbers must be finite doubles)");
  } catch (const json::exception& e) {
    reader.fail(tracker.path(), "not valid JSON: " + cutQuotedToken(withoutExceptionName(e.what()), "'"));
  }
}

json readJsonFile(const std::string& path, const KeyNote& note) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found) throw std::invalid_argument(path + ": no such file");
  if (ec) throw std::invalid_argument(path + ": cannot be read (" + ec.message() + ")");
  // An ifstream opens a directory without complaint and then reads nothing: say what it is.
  if (fs::is_directory(status)) throw std::invalid_argument(path + ": is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot be opened for reading (permissions?)");
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) throw std::invalid_argument(path + ": read error");
  return parseJsonText(text, path, note);
}

JsonReader::JsonReader(std::string source, KeyNote note) : source_(std::move(source)), note_(std::move(note)) {}

std::string JsonReader::member(std::string_view key, std::string_view name) {
  return key.empty() ? std::string(name) : std::string(key) + "." + std::string(name);
}

std::string JsonReader::element(std::string_view key, std::size_t index) {
  return std::string(key) + "[" + std::to_string(index) + "]";
}

std::string JsonReader::describe(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return j.get<bool>() ? "true" : "false";
  if (j.is_string()) return "the string " + cutForMessage(dumpForMessage(j));
  if (j.is_array()) return "a list of " + std::to_string(j.size()) + (j.size() == 1 ? " entry" : " entries");
  if (j.is_object()) return "an object";
  return cutForMessage(dumpForMessage(j));
}

void JsonReader::fail(std::string_view key, std::string_view what) const {
  std::string msg = source_ + ": ";
  if (!key.empty()) {
    msg += key;
    if (note_) msg += note_(key);
    msg += ": ";
  }
  msg += what;
  throw std::invalid_argument(msg);
}

const json& JsonReader::object(const json& j, std::string_view key) const {
  if (!j.is_object()) fail(key, "expected an object, got " + describe(j));
  return j;
}

void JsonReader::knownKeys(const json& j, std::string_view key, std::initializer_list<std::string_view> known) const {
  object(j, key);
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool found = false;
    for (std::string_view k : known) found = found || k == it.key();
    if (found) continue;
    std::string list;
    for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
    fail(member(key, cutForMessage(it.key())), "unknown key (known: " + list + ")");
  }
}

const json& JsonReader::required(const json& j, std::string_view key, std::string_view name) const {
  object(j, key);
  const auto it = j.find(name);
  if (it == j.end()) fail(member(key, name), "missing (required)");
  return *it;
}

double JsonReader::number(const json& j, std::string_view key) const {
  if (!j.is_number()) fail(key, "expected a number, got " + describe(j));
  const double v = j.get<double>();
  // Parsed text cannot hold NaN or inf, but a json built in code can.
  if (!std::isfinite(v)) fail(key, "must be finite, got " + describe(j));
  return v;
}

double JsonReader::positive(const json& j, std::string_view key) const {
  const double v = number(j, key);
  if (!(v > 0.0)) fail(key, "must be positive, got " + describe(j));
  return v;
}

double JsonReader::nonNegative(const json& j, std::string_view key) const {
  const double v = number(j, key);
  if (!(v >= 0.0)) fail(key, "must be >= 0, got " + describe(j));
  return v;
}

long long JsonReader::integer(const json& j, std::string_view key, long long min, long long max) const {
  if (!j.is_number()) fail(key, "expected an integer, got " + describe(j));
  const double v = j.get<double>();
  if (!std::isfinite(v) || std::floor(v) != v) fail(key, "expected an integer, got " + describe(j));
  // Compared as doubles: exact for the ranges readers use (well inside 2^53).
  if (v < static_cast<double>(min) || v > static_cast<double>(max))
    fail(key, "expected an integer from " + std::to_string(min) + " to " + std::to_string(max) + ", got " +
                  describe(j));
  return static_cast<long long>(v);
}

int JsonReader::positiveInteger(const json& j, std::string_view key, int max) const {
  return static_cast<int>(integer(j, key, 1, max));
}

std::string JsonReader::string(const json& j, std::string_view key) const {
  if (!j.is_string()) fail(key, "expected a string, got " + describe(j));
  return j.get<std::string>();
}

bool JsonReader::boolean(const json& j, std::string_view key) const {
  if (!j.is_boolean()) fail(key, "expected true or false, got " + describe(j));
  return j.get<bool>();
}

const json& JsonReader::array(const json& j, std::string_view key) const {
  if (!j.is_array()) fail(key, "expected a list, got " + describe(j));
  return j;
}

const json& JsonReader::array(const json& j, std::string_view key, std::size_t size) const {
  if (!j.is_array() || j.size() != size)
    fail(key, "expected a list of " + std::to_string(size) + (size == 1 ? " entry" : " entries") + ", got " +
                  describe(j));
  return j;
}

Eigen::VectorXd JsonReader::vector(const json& j, std::string_view key, std::size_t size) const {
  array(j, key, size);
  Eigen::VectorXd v(static_cast<Eigen::Index>(size));
  for (std::size_t i = 0; i < size; ++i) v(static_cast<Eigen::Index>(i)) = number(j[i], element(key, i));
  return v;
}

}  // namespace armopt::core
