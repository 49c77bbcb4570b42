#include "armopt/app/command.hpp"

#include "armopt/core/io.hpp"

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

void addColumnsOption(CLI::App& sub, std::string& columns) {
  sub.add_option("--columns", columns,
                 "the table's own column names for armopt's, NAME=FILE_NAME,... (e.g. t=time,u1=tau1); a header cell "
                 "may also carry a unit in brackets, t [ms], q1 [deg], converted to SI (docs/formats.md)");
}

armopt::core::CsvOptions csvOptions(const std::string& columns) {
  armopt::core::CsvOptions o;
  if (!columns.empty()) o.columns = armopt::core::parseColumnMap(columns);
  return o;
}

void requireDistinctFiles(const std::vector<NamedFile>& inputs, const std::vector<NamedFile>& outputs) {
  namespace fs = std::filesystem;
  auto canonical = [](const std::string& p) {
    std::error_code ec;
    const fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
    return ec ? fs::absolute(p).lexically_normal() : c;
  };
  std::vector<std::pair<fs::path, const NamedFile*>> seen;
  for (const NamedFile& f : inputs)
    if (!f.path.empty()) seen.emplace_back(canonical(f.path), &f);
  const std::size_t n_inputs = seen.size();
  for (const NamedFile& f : outputs) {
    if (f.path.empty()) continue;
    const fs::path c = canonical(f.path);
    for (std::size_t k = 0; k < seen.size(); ++k)
      if (seen[k].first == c)
        throw std::invalid_argument(f.option + " " + f.path + ": is also " + seen[k].second->option + " (" +
                                    (k < n_inputs ? "an input of this run: it would be overwritten"
                                                  : "another output of this run") +
                                    "); choose another file name");
    seen.emplace_back(c, &f);
  }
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
                                armopt::core::formatNumber(value));
}

}  // namespace armopt::app
