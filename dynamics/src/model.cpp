#include "armopt/dynamics/model.hpp"

#include "armopt/dynamics/io.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace armopt::dynamics {
namespace {

using json = nlohmann::json;

// Distance from the pin to the joint axis line through `a` above which a model is refused.
constexpr double kPinLineTolerance = 1e-9;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::invalid_argument(source + ": " + what);
}

std::string linkKey(int i, const std::string& key) {
  return "links[" + std::to_string(i) + "]." + key + " (link " + std::to_string(i + 1) + ")";
}

double number(const json& j, const std::string& source, const std::string& key) {
  if (!j.is_number()) fail(source, "'" + key + "' must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(source, "'" + key + "' must be finite");
  return v;
}

// "links[1].size (link 2)", 0 -> "links[1].size[0] (link 2)".
std::string elementKey(const std::string& key, int k) {
  const std::string index = "[" + std::to_string(k) + "]";
  const auto suffix = key.find(" (");
  return suffix == std::string::npos ? key + index : key.substr(0, suffix) + index + key.substr(suffix);
}

Eigen::Vector3d vector3(const json& j, const std::string& source, const std::string& key) {
  if (!j.is_array() || j.size() != 3) fail(source, "'" + key + "' must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) v[k] = number(j[k], source, elementKey(key, k));
  return v;
}

void checkKeys(const json& j, const std::set<std::string>& known, const std::string& source,
               const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!known.count(it.key())) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      fail(source, "unknown key '" + it.key() + "'" + where + " (known: " + list + ")");
    }
  }
}

}  // namespace

void Model::validate() const {
  const std::string src = "model '" + name + "'";
  if (links.empty()) fail(src, "'links' must hold at least one link");
  if (!std::isfinite(gravity)) fail(src, "'gravity' must be finite");
  if (friction.size() != 1 && friction.size() != links.size())
    fail(src, "'friction' must be one number or one per joint (" + std::to_string(links.size()) +
                  "), got " + std::to_string(friction.size()));
  for (std::size_t k = 0; k < friction.size(); ++k)
    if (!std::isfinite(friction[k]) || friction[k] < 0.0)
      fail(src, "'friction' entries must be finite and >= 0 (entry " + std::to_string(k + 1) + ")");
  for (int i = 0; i < nq(); ++i) {
    const Link& l = links[i];
    if (!std::isfinite(l.density) || l.density <= 0.0) fail(src, linkKey(i, "density") + " must be positive");
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(l.size[k]) || l.size[k] <= 0.0) fail(src, linkKey(i, "size") + " entries must be positive");
    if (!l.axis.allFinite() || std::abs(l.axis.norm() - 1.0) > 1e-12)
      fail(src, linkKey(i, "axis") + " must be a unit vector");
    if (!l.a.allFinite()) fail(src, linkKey(i, "a") + " must be finite");
    if (!l.b.allFinite()) fail(src, linkKey(i, "b") + " must be finite");
    if (!l.pin.allFinite()) fail(src, linkKey(i, "pin") + " must be finite");
    const Eigen::Vector3d off = (l.pin - l.a) - l.axis * l.axis.dot(l.pin - l.a);
    if (off.norm() > kPinLineTolerance) {
      std::ostringstream os;
      os << linkKey(i, "pin") << " is " << off.norm()
         << " m from the joint axis line through 'a' (at most 1e-9 allowed): a pin off the axis "
            "would not describe a revolute joint about 'axis'";
      fail(src, os.str());
    }
  }
}

Model modelFromJson(const json& j, const std::string& source) {
  if (!j.is_object()) fail(source, "a model must be a JSON object");
  checkKeys(j, {"name", "gravity", "friction", "links"}, source, "");
  Model m;
  if (j.contains("name")) {
    if (!j["name"].is_string()) fail(source, "'name' must be a string");
    m.name = j["name"].get<std::string>();
  }
  if (j.contains("gravity")) m.gravity = number(j["gravity"], source, "gravity");
  if (!j.contains("links")) fail(source, "missing key 'links'");
  const json& links = j["links"];
  if (!links.is_array() || links.empty()) fail(source, "'links' must be a non-empty array");
  for (std::size_t idx = 0; idx < links.size(); ++idx) {
    const int i = static_cast<int>(idx);
    const json& lj = links[idx];
    if (!lj.is_object())
      fail(source, "links[" + std::to_string(i) + "] (link " + std::to_string(i + 1) + ") must be an object");
    checkKeys(lj, {"density", "size", "axis", "a", "b", "pin"}, source,
              " in links[" + std::to_string(i) + "] (link " + std::to_string(i + 1) + ")");
    Link l;
    for (const char* key : {"density", "size", "axis", "a", "b"})
      if (!lj.contains(key)) fail(source, "missing key " + linkKey(i, key));
    l.density = number(lj["density"], source, linkKey(i, "density"));
    if (l.density <= 0.0) fail(source, linkKey(i, "density") + " must be positive");
    l.size = vector3(lj["size"], source, linkKey(i, "size"));
    if ((l.size.array() <= 0.0).any()) fail(source, linkKey(i, "size") + " entries must be positive");
    const Eigen::Vector3d axis = vector3(lj["axis"], source, linkKey(i, "axis"));
    const double axis_norm = axis.norm();
    if (!(axis_norm > 0.0)) fail(source, linkKey(i, "axis") + " must be a non-zero vector");
    // An axis that is already unit to rounding (as every saved one is) is kept as written:
    // dividing it by its computed norm again would move it by an ulp, and a saved model would
    // not load back exactly.
    l.axis = std::abs(axis_norm - 1.0) <= 4 * std::numeric_limits<double>::epsilon() ? axis : Eigen::Vector3d(axis / axis_norm);
    l.a = vector3(lj["a"], source, linkKey(i, "a"));
    l.b = vector3(lj["b"], source, linkKey(i, "b"));
    if (lj.contains("pin")) {
      l.pin = vector3(lj["pin"], source, linkKey(i, "pin"));
      l.pin_given = true;
    } else {
      l.pin = l.a;
    }
    m.links.push_back(l);
  }
  if (j.contains("friction")) {
    const json& f = j["friction"];
    m.friction.clear();
    if (f.is_array()) {
      if (f.size() != m.links.size())
        fail(source, "'friction' as an array needs one entry per joint (" +
                         std::to_string(m.links.size()) + "), got " + std::to_string(f.size()));
      for (std::size_t k = 0; k < f.size(); ++k) {
        const std::string key = "friction[" + std::to_string(k) + "] (joint " + std::to_string(k + 1) + ")";
        m.friction.push_back(number(f[k], source, key));
        if (m.friction.back() < 0.0) fail(source, "'" + key + "' must be >= 0");
      }
    } else {
      m.friction.push_back(number(f, source, "friction"));
      if (m.friction.back() < 0.0) fail(source, "'friction' must be >= 0");
    }
  }
  try {
    m.validate();
  } catch (const std::invalid_argument& e) {
    // Re-issue with the file's name in front of the message.
    std::string msg = e.what();
    const std::string prefix = "model '" + m.name + "': ";
    if (msg.rfind(prefix, 0) == 0) msg = msg.substr(prefix.size());
    fail(source, msg);
  }
  return m;
}

Model loadModel(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open model file");
  // The parser's position as a key path (e.g. links[1].density), so that an error the parser
  // raises itself -- a number too large for a double, such as 1e999 -- names the key and the link.
  struct Level {
    bool array;
    int index;
    std::string key;
  };
  std::vector<Level> levels;
  auto track = [&levels](int, json::parse_event_t event, json& parsed) {
    auto nextElement = [&levels] {
      if (!levels.empty() && levels.back().array) ++levels.back().index;
    };
    switch (event) {
      case json::parse_event_t::object_start: nextElement(); levels.push_back({false, -1, ""}); break;
      case json::parse_event_t::array_start: nextElement(); levels.push_back({true, -1, ""}); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!levels.empty()) levels.pop_back();
        break;
      case json::parse_event_t::key:
        if (!levels.empty() && parsed.is_string()) levels.back().key = parsed.get<std::string>();
        break;
      case json::parse_event_t::value: nextElement(); break;
    }
    return true;
  };
  auto where = [&levels] {
    std::string p;
    for (std::size_t k = 0; k < levels.size(); ++k) {
      const bool last = k + 1 == levels.size();
      if (levels[k].array)
        p += "[" + std::to_string(levels[k].index + (last ? 1 : 0)) + "]";  // the element being read
      else
        p += (p.empty() ? "" : ".") + levels[k].key;
    }
    if (p.rfind("links[", 0) == 0) {
      const auto close = p.find(']');
      const int link = std::stoi(p.substr(6, close - 6)) + 1;
      p += " (link " + std::to_string(link) + ")";
    }
    return p;
  };
  json j;
  try {
    j = json::parse(in, track);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(path + ": not valid JSON (" + std::string(e.what()) + ")");
  } catch (const json::exception& e) {
    throw std::invalid_argument(path + ": not valid JSON at '" + where() + "' (" + std::string(e.what()) +
                                "): numbers must be finite doubles");
  }
  return modelFromJson(j, path);
}

json modelToJson(const Model& model) {
  json j;
  j["name"] = model.name;
  j["gravity"] = model.gravity;
  if (model.friction.size() == 1)
    j["friction"] = model.friction[0];
  else
    j["friction"] = model.friction;
  json links = json::array();
  auto arr = [](const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  for (const Link& l : model.links) {
    json lj;
    lj["density"] = l.density;
    lj["size"] = arr(l.size);
    lj["axis"] = arr(l.axis);
    lj["a"] = arr(l.a);
    lj["b"] = arr(l.b);
    if (l.pin_given) lj["pin"] = arr(l.pin);
    links.push_back(lj);
  }
  j["links"] = links;
  return j;
}

void saveModel(const Model& model, const std::string& path) {
  model.validate();
  writeFileAtomically(path, modelToJson(model).dump(2) + "\n");
}

Model defaultArm() {
  Model m;
  m.name = "arm3";
  m.gravity = 9.81;
  m.friction = {0.2};
  auto link = [](Eigen::Vector3d size, Eigen::Vector3d axis, Eigen::Vector3d a, Eigen::Vector3d b) {
    Link l;
    l.density = 2700.0;
    l.size = size;
    l.axis = axis;
    l.a = a;
    l.b = b;
    l.pin = a;
    return l;
  };
  m.links.push_back(link({0.30, 0.30, 1.00}, {0, 0, 1}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.50}));
  m.links.push_back(link({0.06, 0.50, 0.06}, {1, 0, 0}, {0.20, 0.0, 0.50}, {0.0, 0.25, 0.0}));
  m.links.push_back(link({0.05, 0.40, 0.05}, {1, 0, 0}, {0.055, 0.25, 0.0}, {0.0, 0.20, 0.0}));
  return m;
}

Eigen::Matrix<double, 3, 2> reactionBasis(const Eigen::Vector3d& axis) {
  Eigen::Matrix<double, 3, 2> S;
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  auto isCoordinate = [&](int k) {
    return axis[(k + 1) % 3] == 0.0 && axis[(k + 2) % 3] == 0.0 && std::abs(axis[k]) == 1.0;
  };
  if (isCoordinate(2)) {
    S << ex, ey;
  } else if (isCoordinate(0)) {
    S << ey, ez;
  } else if (isCoordinate(1)) {
    S << ez, ex;
  } else {
    int c = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(axis[k]) < std::abs(axis[c])) c = k;
    const Eigen::Vector3d e1 = axis.cross(Eigen::Vector3d::Unit(c)).normalized();
    S << e1, axis.cross(e1);
  }
  return S;
}

}  // namespace armopt::dynamics
