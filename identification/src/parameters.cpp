#include "armopt/identification/parameters.hpp"

#include <sstream>
#include <stdexcept>

namespace armopt::identification {

int FitSpec::count(int joints) const {
  int c = 0;
  for (bool b : densities) c += b ? 1 : 0;
  if (friction == FrictionFit::Shared) c += 1;
  if (friction == FrictionFit::PerJoint) c += joints;
  return c;
}

bool FitSpec::empty() const { return count(static_cast<int>(densities.size())) == 0; }

FitSpec FitSpec::all(int links, FrictionFit friction) {
  FitSpec s;
  s.densities.assign(static_cast<std::size_t>(links), true);
  s.friction = friction;
  return s;
}

FitSpec FitSpec::parse(const std::string& text, int links) {
  FitSpec s;
  s.densities.assign(static_cast<std::size_t>(links), false);
  const std::string accepted = "accepted: friction, friction:per-joint, densities, density1..density" +
                               std::to_string(links) + ", comma-separated";
  std::stringstream ss(text);
  std::string item;
  int items = 0;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    item = b == std::string::npos ? "" : item.substr(b, e - b + 1);
    if (item.empty()) continue;
    ++items;
    if (item == "friction" || item == "friction:shared" || item == "friction:per-joint") {
      const FrictionFit f = item == "friction:per-joint" ? FrictionFit::PerJoint : FrictionFit::Shared;
      if (s.friction != FrictionFit::None && s.friction != f)
        throw std::invalid_argument("--fit: '" + item + "' conflicts with an earlier friction entry (fit friction " +
                                    "either shared or per joint)");
      s.friction = f;
    } else if (item == "densities") {
      s.densities.assign(static_cast<std::size_t>(links), true);
    } else if (item.rfind("density", 0) == 0 && item.size() > 7 &&
               item.find_first_not_of("0123456789", 7) == std::string::npos) {
      const int i = std::stoi(item.substr(7));
      if (i < 1 || i > links)
        throw std::invalid_argument("--fit: '" + item + "': the model has links 1.." + std::to_string(links));
      s.densities[static_cast<std::size_t>(i - 1)] = true;
    } else {
      throw std::invalid_argument("--fit: unknown parameter '" + item + "' (" + accepted + ")");
    }
  }
  if (items == 0) throw std::invalid_argument("--fit: nothing to fit (" + accepted + ")");
  return s;
}

ParameterMap::ParameterMap(const dynamics::Model& model, const FitSpec& spec)
    : model_(&model), spec_(spec), n_(model.nq()) {
  if (static_cast<int>(spec.densities.size()) != n_)
    throw std::invalid_argument("ParameterMap: the fit names " + std::to_string(spec.densities.size()) +
                                " density flags for a model of " + std::to_string(n_) + " links");
  step_per_joint_ = spec.friction == FrictionFit::PerJoint || model.frictionPerJoint();
  const int nk = step_per_joint_ ? n_ : 1;
  nominal_p_.resize(n_ + nk);
  for (int i = 0; i < n_; ++i) nominal_p_[i] = model.links[i].density;
  for (int k = 0; k < nk; ++k) nominal_p_[n_ + k] = model.frictionOf(step_per_joint_ ? k : 0);
  fixed_ = nominal_p_;

  std::vector<Eigen::VectorXd> columns;
  std::vector<double> scales;
  auto add = [&](const std::string& name, int link, const Eigen::VectorXd& g, double scale) {
    names_.push_back(name);
    link_.push_back(link);
    columns.push_back(g);
    scales.push_back(scale);
  };
  for (int i = 0; i < n_; ++i) {
    if (!spec.densities[i]) continue;
    Eigen::VectorXd g = Eigen::VectorXd::Zero(np());
    g[i] = 1.0;
    fixed_[i] = 0.0;
    add("density" + std::to_string(i + 1), i, g, model.links[i].density);
  }
  auto frictionScale = [](double k) { return k > 0.0 ? k : 1.0; };
  if (spec.friction == FrictionFit::Shared) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(np());
    g.tail(nk).setOnes();
    fixed_.tail(nk).setZero();
    add("friction", -1, g, frictionScale(nominal_p_.tail(nk).mean()));
  } else if (spec.friction == FrictionFit::PerJoint) {
    for (int k = 0; k < n_; ++k) {
      Eigen::VectorXd g = Eigen::VectorXd::Zero(np());
      g[n_ + k] = 1.0;
      fixed_[n_ + k] = 0.0;
      add("friction" + std::to_string(k + 1), -1, g, frictionScale(nominal_p_[n_ + k]));
    }
  }
  scale_ = Eigen::Map<Eigen::VectorXd>(scales.data(), static_cast<Eigen::Index>(scales.size()));
  dp_dtheta_.resize(np(), nf());
  for (int j = 0; j < nf(); ++j) dp_dtheta_.col(j) = columns[j] * scale_[j];
}

Eigen::VectorXd ParameterMap::nominalTheta() const {
  Eigen::VectorXd theta(nf());
  for (int j = 0; j < nf(); ++j) {
    if (link_[j] >= 0) {
      theta[j] = 1.0;
    } else if (spec_.friction == FrictionFit::Shared) {
      theta[j] = nominal_p_.tail(np() - n_).mean() / scale_[j];
    } else {
      theta[j] = nominal_p_[n_ + (j - (nf() - n_))] / scale_[j];
    }
  }
  return theta;
}

Eigen::VectorXd ParameterMap::lowerBounds() const {
  Eigen::VectorXd lb(nf());
  for (int j = 0; j < nf(); ++j) lb[j] = link_[j] >= 0 ? 1e-3 : 0.0;
  return lb;
}

Eigen::VectorXd ParameterMap::full(const Eigen::VectorXd& theta) const {
  Eigen::VectorXd p;
  full(theta, p);
  return p;
}

void ParameterMap::full(const Eigen::VectorXd& theta, Eigen::VectorXd& p) const {
  if (theta.size() != nf())
    throw std::invalid_argument("ParameterMap: expected " + std::to_string(nf()) + " fitted values, got " +
                                std::to_string(theta.size()));
  p = fixed_;
  p.noalias() += dp_dtheta_ * theta;
}

dynamics::Model ParameterMap::apply(const Eigen::VectorXd& theta) const {
  const Eigen::VectorXd p = full(theta);
  dynamics::Model m = *model_;
  for (int i = 0; i < n_; ++i) m.links[i].density = p[i];
  m.friction.assign(p.data() + n_, p.data() + p.size());
  return m;
}

}  // namespace armopt::identification
