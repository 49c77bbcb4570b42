#include "armopt/app/command.hpp"

#include "armopt/dynamics/io.hpp"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <stdexcept>

namespace armopt::app {

std::vector<CommandEntry>& commandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

bool registerCommand(const std::string& name, CommandSetup setup) {
  commandRegistry().push_back({name, std::move(setup)});
  return true;
}

void addJsonFlag(CLI::App& sub, GlobalOptions& global) {
  sub.add_flag("--json", global.json, "print machine-readable results (JSON) on stdout");
}

void printJson(const nlohmann::json& j) { std::cout << j.dump(2) << std::endl; }

void requireOutputPath(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  if (path.empty()) throw std::invalid_argument(option + ": empty file name");
  const fs::path target(path);
  std::error_code ec;
  if (fs::is_directory(target, ec))
    throw std::invalid_argument(option + " " + path + ": is a directory (expected a file name)");
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  if (!fs::is_directory(dir, ec))
    throw std::invalid_argument(option + " " + path + ": directory '" + dir.string() + "' does not exist");
}

void requirePositive(double value, const std::string& option, const std::string& unit) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw std::invalid_argument(option + ": must be a positive number of " + unit + ", got " +
                                armopt::dynamics::formatNumber(value));
}

}  // namespace armopt::app
