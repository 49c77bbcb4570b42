// PlantDistribution: relative spreads or an identification fit as a truncated Gaussian over the
// densities and friction entries (monte_carlo.hpp).
#include "armopt/control/monte_carlo.hpp"

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>

namespace armopt::control {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string indexedName(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

std::vector<std::string> parameterNames(int links, int friction_entries) {
  std::vector<std::string> names;
  for (int i = 1; i <= links; ++i) names.push_back(indexedName("density", i));
  if (friction_entries == 1)
    names.emplace_back("friction");
  else
    for (int i = 1; i <= friction_entries; ++i) names.push_back(indexedName("friction", i));
  return names;
}

double numberOrNaN(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : kNaN; }

// The {"value", "std"} entries of one field of the fit file.
void readEntries(const nlohmann::json& fit, const char* key, std::vector<double>& value, std::vector<double>& std,
                 const std::string& who) {
  if (!fit.contains(key) || !fit[key].is_array() || fit[key].empty())
    throw std::invalid_argument(who + ": \"" + key + "\" must be an array of {\"value\", \"std\"} (an identify fit)");
  for (const nlohmann::json& e : fit[key]) {
    if (!e.is_object() || !e.contains("value") || !e["value"].is_number())
      throw std::invalid_argument(who + ": every \"" + key + "\" entry needs a numeric \"value\"");
    value.push_back(e["value"].get<double>());
    std.push_back(e.contains("std") ? numberOrNaN(e["std"]) : kNaN);
  }
}

}  // namespace

PlantDistribution::PlantDistribution(const dynamics::Model& model, Eigen::VectorXd mean, Eigen::MatrixXd covariance,
                                     std::vector<std::string> names)
    : model_(model), mean_(std::move(mean)), covariance_(std::move(covariance)), names_(std::move(names)) {
  const Eigen::Index np = mean_.size();
  for (Eigen::Index j = 0; j < np; ++j) {
    if (!(mean_(j) >= 0.0) || !std::isfinite(mean_(j)))
      throw std::invalid_argument("PlantDistribution: " + names_[static_cast<std::size_t>(j)] +
                                  " must be finite and >= 0 (got " + std::to_string(mean_(j)) + ")");
    if (mean_(j) == 0.0) {  // an empty box: the entry stays 0
      covariance_.row(j).setZero();
      covariance_.col(j).setZero();
    }
  }
  // Sigma = P' L D L' P (pivoted LDL'), so F = P' L D^(1/2) has F F' = Sigma even when Sigma is
  // singular (a combination the identification could not separate).
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(covariance_);
  Eigen::VectorXd d = ldlt.vectorD();
  const double scale = std::max(d.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());
  if (ldlt.info() != Eigen::Success || (d.array() < -1e-10 * scale).any())
    throw std::invalid_argument(
        "PlantDistribution: the covariance is not positive semi-definite (check the fit's correlation matrix)");
  d = d.cwiseMax(0.0).cwiseSqrt();
  Eigen::MatrixXd L = ldlt.matrixL();
  L = L * d.asDiagonal();
  factor_ = ldlt.transpositionsP().transpose() * L;
}

PlantDistribution PlantDistribution::fromSpread(const dynamics::Model& nominal, const PlantSpread& spread) {
  if (!(spread.density >= 0.0) || !(spread.friction >= 0.0) || !std::isfinite(spread.density) ||
      !std::isfinite(spread.friction))
    throw std::invalid_argument("PlantDistribution::fromSpread: the relative spreads (density, friction) must be "
                                "finite and >= 0, e.g. density=0.05,friction=0.2");
  nominal.validate();
  const int links = nominal.nq(), nf = static_cast<int>(nominal.friction.size());
  Eigen::VectorXd mean(links + nf), sigma(links + nf);
  for (int i = 0; i < links; ++i) {
    mean(i) = nominal.links[static_cast<std::size_t>(i)].density;
    sigma(i) = spread.density * mean(i);
  }
  for (int i = 0; i < nf; ++i) {
    mean(links + i) = nominal.friction[static_cast<std::size_t>(i)];
    sigma(links + i) = spread.friction * mean(links + i);
  }
  return PlantDistribution(nominal, mean, sigma.cwiseAbs2().asDiagonal(), parameterNames(links, nf));
}

PlantDistribution PlantDistribution::fromFit(const dynamics::Model& model, const nlohmann::json& fit) {
  const std::string who = "fit file";
  if (!fit.is_object()) throw std::invalid_argument(who + ": expected a JSON object written by armopt identify");
  std::vector<double> dv, ds, fv, fs;
  readEntries(fit, "densities", dv, ds, who);
  readEntries(fit, "friction", fv, fs, who);
  const int links = model.nq(), nf = static_cast<int>(fv.size());
  if (static_cast<int>(dv.size()) != links)
    throw std::invalid_argument(who + ": " + std::to_string(dv.size()) + " densities for a " + std::to_string(links) +
                                "-link model: the fit is of another arm (give the model it was identified on)");
  if (nf != 1 && nf != links)
    throw std::invalid_argument(who + ": \"friction\" needs one entry (shared) or one per joint (" +
                                std::to_string(links) + "), got " + std::to_string(nf));
  const std::vector<std::string> names = parameterNames(links, nf);
  const int np = links + nf;
  Eigen::VectorXd mean(np), sd(np);
  for (int i = 0; i < links; ++i) mean(i) = dv[static_cast<std::size_t>(i)], sd(i) = ds[static_cast<std::size_t>(i)];
  for (int i = 0; i < nf; ++i) mean(links + i) = fv[static_cast<std::size_t>(i)], sd(links + i) = fs[static_cast<std::size_t>(i)];

  // The correlation is over "parameters" (the fitted names); map them onto p.
  std::vector<int> index;
  if (fit.contains("parameters") && fit["parameters"].is_array())
    for (const nlohmann::json& name : fit["parameters"]) {
      const std::string s = name.is_string() ? name.get<std::string>() : std::string();
      const auto it = std::find(names.begin(), names.end(), s);
      if (it == names.end())
        throw std::invalid_argument(who + ": parameter \"" + s + "\" is not one of this model's (density<i>, friction" +
                                    (nf == 1 ? std::string(")") : std::string("<i>)")));
      index.push_back(static_cast<int>(it - names.begin()));
    }
  const nlohmann::json correlation = fit.contains("correlation") ? fit["correlation"] : nlohmann::json();
  const std::size_t nfit = index.size();
  if (nfit > 0 && (!correlation.is_array() || correlation.size() != nfit))
    throw std::invalid_argument(who + ": \"correlation\" must be a " + std::to_string(nfit) + " x " +
                                std::to_string(nfit) + " matrix over \"parameters\"");
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(np, np);
  std::vector<bool> varied(static_cast<std::size_t>(np), false);
  for (std::size_t a = 0; a < nfit; ++a) {
    if (!correlation[a].is_array() || correlation[a].size() != nfit)
      throw std::invalid_argument(who + ": \"correlation\" row " + std::to_string(a + 1) + " needs " +
                                  std::to_string(nfit) + " entries");
    const int i = index[a];
    if (!std::isfinite(sd(i)) || !(sd(i) >= 0.0)) continue;
    for (std::size_t b = 0; b < nfit; ++b) {
      const int j = index[b];
      const double r = numberOrNaN(correlation[a][b]);
      if (!std::isfinite(sd(j)) || !std::isfinite(r)) continue;
      if (std::abs(r) > 1.0 + 1e-12 || std::abs(r - numberOrNaN(correlation[b][a])) > 1e-12 ||
          (a == b && std::abs(r - 1.0) > 1e-12))
        throw std::invalid_argument(who + ": \"correlation\" must be symmetric with a unit diagonal and entries in "
                                          "[-1, 1] (entry " + std::to_string(a + 1) + ", " + std::to_string(b + 1) + ")");
      cov(i, j) = sd(i) * sd(j) * std::clamp(r, -1.0, 1.0);
    }
    varied[static_cast<std::size_t>(i)] = cov(i, i) > 0.0;
  }
  PlantDistribution d(model, mean, cov, names);
  d.model_.friction.assign(static_cast<std::size_t>(nf), 0.0);  // the fit's layout
  std::string fixed;
  for (int j = 0; j < np; ++j)
    if (!varied[static_cast<std::size_t>(j)]) fixed += (fixed.empty() ? "" : ", ") + names[static_cast<std::size_t>(j)];
  if (!fixed.empty())
    d.notes_.push_back("held at the fit's values (not fitted, or no standard error: not excited): " + fixed);
  return d;
}

PlantDistribution PlantDistribution::fromFitFile(const dynamics::Model& model, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read the fit file " + path + " (give an armopt identify --out file)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument("fit file " + path + " is not valid JSON: " + e.what());
  }
  try {
    return fromFit(model, j);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

Eigen::VectorXd PlantDistribution::draw(std::mt19937_64& rng) const {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index np = mean_.size();
  Eigen::VectorXd z(np), p(np);
  for (int attempt = 0; attempt < 10000; ++attempt) {
    for (Eigen::Index j = 0; j < np; ++j) z(j) = normal(rng);
    p.noalias() = factor_ * z;
    p += mean_;
    if (((p - mean_).cwiseAbs().array() <= 0.5 * mean_.array()).all()) return p;
  }
  throw std::invalid_argument("PlantDistribution: 10000 draws in a row fell outside [0.5, 1.5] x the mean: the "
                              "spread is far wider than the truncation box (give smaller spreads)");
}

dynamics::Model PlantDistribution::plant(const Eigen::Ref<const Eigen::VectorXd>& p) const {
  const int links = model_.nq(), nf = static_cast<int>(model_.friction.size());
  if (p.size() != links + nf)
    throw std::invalid_argument("PlantDistribution::plant: p needs " + std::to_string(links + nf) + " entries");
  dynamics::Model m = model_;
  for (int i = 0; i < links; ++i) m.links[static_cast<std::size_t>(i)].density = p(i);
  for (int i = 0; i < nf; ++i) m.friction[static_cast<std::size_t>(i)] = p(links + i);
  return m;
}

}  // namespace armopt::control
