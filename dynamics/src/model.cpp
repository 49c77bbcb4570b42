#include "armopt/dynamics/model.hpp"

#include "armopt/dynamics/limits.hpp"

#include "armopt/core/io.hpp"  // writeFileAtomically
#include "armopt/core/json_reader.hpp"

#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace armopt::dynamics {
namespace {

using json = nlohmann::json;
using core::JsonReader;

// Distance from the pin to the joint axis line through `a` above which a model is refused.
constexpr double kPinLineTolerance = 1e-9;

// Users count links and joints from 1, JSON paths from 0: "links[1].size" gets " (link 2)",
// "friction[2]" gets " (joint 3)".
std::string linkNote(std::string_view key) {
  for (const auto& [prefix, word] : {std::pair{std::string_view("links["), " (link "},
                                     std::pair{std::string_view("friction["), " (joint "}}) {
    if (!key.starts_with(prefix)) continue;
    std::size_t index = 0;
    const char* first = key.data() + prefix.size();
    const auto [end, ec] = std::from_chars(first, key.data() + key.size(), index);
    if (ec == std::errc() && end != first) return word + std::to_string(index + 1) + ")";
  }
  return "";
}

JsonReader modelReader(const std::string& source) { return JsonReader(source, linkNote); }

std::string linkKey(int i, std::string_view name) {
  return JsonReader::member(JsonReader::element("links", static_cast<std::size_t>(i)), name);
}

// A number as a message shows it: the shortest text that reads back to it, or nan / inf.
std::string show(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return json(v).dump();
}

std::string frictionKey(const Model& m, std::size_t k) {
  return m.friction.size() == 1 ? std::string("friction") : JsonReader::element("friction", k);
}

// Every entry of size, a, b and pin within ModelLimits::max_length (m).
void checkLengths(const Link& l, const JsonReader& r, int i) {
  for (const auto& [name, v] : {std::pair{"size", &l.size}, std::pair{"a", &l.a}, std::pair{"b", &l.b},
                                std::pair{"pin", &l.pin}})
    for (int k = 0; k < 3; ++k)
      if (std::abs((*v)[k]) > ModelLimits::max_length)
        r.fail(JsonReader::element(linkKey(i, name), static_cast<std::size_t>(k)),
               "|value| must be at most " + show(ModelLimits::max_length) + " m, got " + show((*v)[k]));
}

// The checks of Model::validate, reported in the name of `r` (the file's when loading, so that
// the message names the file).
void checkModel(const Model& m, const JsonReader& r) {
  if (m.links.empty()) r.fail("links", "must hold at least one link");
  if (!std::isfinite(m.gravity)) r.fail("gravity", "must be finite, got " + show(m.gravity));
  if (std::abs(m.gravity) > ModelLimits::max_gravity)
    r.fail("gravity", "|gravity| must be at most " + show(ModelLimits::max_gravity) + " m/s^2 (100 g), got " +
                          show(m.gravity));
  if (m.friction.size() != 1 && m.friction.size() != m.links.size())
    r.fail("friction", "must be one number or one per joint (" + std::to_string(m.links.size()) + "), got " +
                           std::to_string(m.friction.size()));
  for (std::size_t k = 0; k < m.friction.size(); ++k)
    if (!std::isfinite(m.friction[k]) || m.friction[k] < 0.0)
      r.fail(frictionKey(m, k), "must be finite and >= 0, got " + show(m.friction[k]));
    else if (m.friction[k] > ModelLimits::max_friction)
      r.fail(frictionKey(m, k), "must be at most " + show(ModelLimits::max_friction) + " N m s/rad, got " +
                                    show(m.friction[k]));
  for (int i = 0; i < m.nq(); ++i) {
    const Link& l = m.links[static_cast<std::size_t>(i)];
    if (!std::isfinite(l.density) || l.density <= 0.0)
      r.fail(linkKey(i, "density"), "must be positive, got " + show(l.density));
    if (l.density > ModelLimits::max_density)
      r.fail(linkKey(i, "density"), "must be at most " + show(ModelLimits::max_density) + " kg/m^3, got " +
                                        show(l.density));
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(l.size[k]) || l.size[k] <= 0.0)
        r.fail(JsonReader::element(linkKey(i, "size"), static_cast<std::size_t>(k)),
               "must be positive, got " + show(l.size[k]));
    if (!l.axis.allFinite() || std::abs(l.axis.norm() - 1.0) > 1e-12) r.fail(linkKey(i, "axis"), "must be a unit vector");
    if (!l.a.allFinite()) r.fail(linkKey(i, "a"), "must be finite");
    if (!l.b.allFinite()) r.fail(linkKey(i, "b"), "must be finite");
    if (!l.pin.allFinite()) r.fail(linkKey(i, "pin"), "must be finite");
    checkLengths(l, r, i);
    const Eigen::Vector3d off = (l.pin - l.a) - l.axis * l.axis.dot(l.pin - l.a);
    if (off.norm() > kPinLineTolerance) {
      std::ostringstream os;
      os << "is " << off.norm()
         << " m from the joint axis line through 'a' (at most 1e-9 allowed): a pin off the axis "
            "would not describe a revolute joint about 'axis'";
      r.fail(linkKey(i, "pin"), os.str());
    }
  }
}

// The axis divided by its length. An axis that is already unit to rounding (as every saved one
// is) is kept as written: dividing it by its computed norm again would move it by an ulp, and a
// saved model would not load back exactly.
Eigen::Vector3d unitAxis(const Eigen::Vector3d& axis, const JsonReader& r, const std::string& key) {
  const double largest = axis.cwiseAbs().maxCoeff();
  if (!(largest > 0.0)) r.fail(key, "must be a non-zero vector");
  if (std::abs(axis.norm() - 1.0) <= 4 * std::numeric_limits<double>::epsilon()) return axis;
  // Scaled first, entry by entry, by the power of two of its largest entry (exact), so that the
  // squares in the norm neither overflow ([1e200, 0, 0]) nor underflow ([1e-200, 0, 0]); where
  // they would not have, the result is the same bit for bit.
  const int exponent = std::ilogb(largest);
  const Eigen::Vector3d scaled = axis.unaryExpr([exponent](double v) { return std::scalbn(v, -exponent); });
  return scaled / scaled.norm();
}

Link linkFromJson(const json& lj, const JsonReader& r, int i) {
  const std::string key = JsonReader::element("links", static_cast<std::size_t>(i));
  r.knownKeys(lj, key, {"density", "size", "axis", "a", "b", "pin"});
  Link l;
  l.density = r.positive(r.required(lj, key, "density"), linkKey(i, "density"));
  const std::string size_key = linkKey(i, "size");
  const json& size = r.array(r.required(lj, key, "size"), size_key, 3);
  for (std::size_t k = 0; k < 3; ++k)
    l.size[static_cast<Eigen::Index>(k)] = r.positive(size[k], JsonReader::element(size_key, k));
  const std::string axis_key = linkKey(i, "axis");
  l.axis = unitAxis(r.vector(r.required(lj, key, "axis"), axis_key, 3), r, axis_key);
  l.a = r.vector(r.required(lj, key, "a"), linkKey(i, "a"), 3);
  l.b = r.vector(r.required(lj, key, "b"), linkKey(i, "b"), 3);
  if (lj.contains("pin")) {
    l.pin = r.vector(lj["pin"], linkKey(i, "pin"), 3);
    l.pin_given = true;
  } else {
    l.pin = l.a;
  }
  return l;
}

// One number for every joint, or a list of one per joint.
std::vector<double> frictionFromJson(const json& f, const JsonReader& r, std::size_t joints) {
  if (!f.is_array()) return {r.nonNegative(f, "friction")};
  if (f.size() != joints)
    r.fail("friction", "expected one number, or a list of one per joint (" + std::to_string(joints) + "), got " +
                           JsonReader::describe(f));
  std::vector<double> out;
  for (std::size_t k = 0; k < f.size(); ++k) out.push_back(r.nonNegative(f[k], JsonReader::element("friction", k)));
  return out;
}

}  // namespace

std::string stateMagnitudeProblem(const Eigen::VectorXd& x, int n) {
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const bool angle = i < n;
    const double limit = angle ? StateLimits::max_angle : StateLimits::max_speed;
    if (std::isfinite(x[i]) && std::abs(x[i]) <= limit) continue;
    const std::string name = (angle ? "q" : "qd") + std::to_string((angle ? i : i - n) + 1);
    return name + " = " + show(x[i]) + " is beyond |" + (angle ? "q| <= 1e4 rad" : "qd| <= 1e3 rad/s") +
           " (docs/formats.md: state limits)";
  }
  return "";
}

void requirePhysicalParameters(const Eigen::Ref<const Eigen::VectorXd>& densities,
                               const Eigen::Ref<const Eigen::VectorXd>& friction, const char* who) {
  for (Eigen::Index i = 0; i < densities.size(); ++i)
    if (!(densities[i] > 0.0 && std::isfinite(densities[i])))
      throw std::invalid_argument(std::string(who) + ": density " + std::to_string(i + 1) + " = " + show(densities[i]) +
                                  " is not physical: a density must be finite and > 0 (kg/m^3)");
  for (Eigen::Index i = 0; i < friction.size(); ++i)
    if (!(friction[i] >= 0.0 && std::isfinite(friction[i])))
      throw std::invalid_argument(std::string(who) + ": friction " + std::to_string(i + 1) + " = " + show(friction[i]) +
                                  " is not physical: friction must be finite and >= 0 (N m s/rad)");
}

void Model::validate() const { checkModel(*this, modelReader("model '" + name + "'")); }

Model modelFromJson(const json& j, const std::string& source) {
  const JsonReader r = modelReader(source);
  // Every key but the name is required: a model that forgot its gravity or friction would
  // otherwise simulate with a default nobody chose.
  r.knownKeys(j, "", {"name", "gravity", "friction", "links"});
  Model m;
  if (j.contains("name")) m.name = r.string(j["name"], "name");
  m.gravity = r.number(r.required(j, "", "gravity"), "gravity");
  const json& links = r.array(r.required(j, "", "links"), "links");
  if (links.empty()) r.fail("links", "must hold at least one link");
  for (std::size_t i = 0; i < links.size(); ++i) m.links.push_back(linkFromJson(links[i], r, static_cast<int>(i)));
  m.friction = frictionFromJson(r.required(j, "", "friction"), r, m.links.size());
  checkModel(m, r);
  return m;
}

Model loadModel(const std::string& path) { return modelFromJson(core::readJsonFile(path, linkNote), path); }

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
  core::writeFileAtomically(path, modelToJson(model).dump(2) + "\n");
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
