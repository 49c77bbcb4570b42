// Subcommands of the `armopt` command line. Each apps/commands/cmd_<name>.cpp defines a
// registration function and registers it with ARMOPT_REGISTER_COMMAND; main() builds the CLI11
// app from the registry, runs the chosen command and turns any exception into one stderr line
// and a non-zero exit.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "armopt/core/io.hpp"

#include <functional>
#include <string>
#include <vector>

namespace armopt::app {

// Options every command shares.
struct GlobalOptions {
  bool json = false;  // --json: machine-readable results on stdout
};

// Adds the subcommand to `parent` and returns the function to run once parsing succeeded.
// The function returns the process exit code (0 on success).
using CommandSetup = std::function<std::function<int()>(CLI::App& parent, GlobalOptions& global)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

std::vector<CommandEntry>& commandRegistry();
bool registerCommand(const std::string& name, CommandSetup setup);

// Adds the --json flag to a subcommand.
void addJsonFlag(CLI::App& sub, GlobalOptions& global);

// Adds --columns NAME=FILE_NAME,... (armopt's column names for a lab's table) to a command that
// reads a table, and turns its text into the reader's options.
void addColumnsOption(CLI::App& sub, std::string& columns);
armopt::core::CsvOptions csvOptions(const std::string& columns);

// Prints a JSON document on stdout (one line per document, pretty-printed).
void printJson(const nlohmann::json& j);

// Checks, before any work is done, that an output file can be created at `path`: its directory
// exists and `path` is not a directory. Throws std::invalid_argument naming `option` and the path.
// (The write itself stays whole-or-nothing: armopt::core::writeFileAtomically.)
void requireOutputPath(const std::string& path, const std::string& option);

// A file named on the command line (or found through one, like a problem's model file), with the
// option that named it, for requireDistinctFiles.
struct NamedFile {
  std::string option;  // e.g. "--out", or "--problem's model"
  std::string path;
};

// Refuses, before any work, an output that is one of the inputs or another output of the same
// run (derived files such as traj.duals.json included). Paths are compared after
// std::filesystem::weakly_canonical, which resolves ".", "..", symbolic links and the working
// directory also for a file that does not exist yet. Empty paths are skipped.
void requireDistinctFiles(const std::vector<NamedFile>& inputs, const std::vector<NamedFile>& outputs);

// Throws std::invalid_argument naming `option` unless `value` is finite and > 0 (`unit` ends the
// message, e.g. "seconds").
void requirePositive(double value, const std::string& option, const std::string& unit);

}  // namespace armopt::app

#define ARMOPT_CONCAT_INNER(a, b) a##b
#define ARMOPT_CONCAT(a, b) ARMOPT_CONCAT_INNER(a, b)
#define ARMOPT_REGISTER_COMMAND(name, setup) \
  static const bool ARMOPT_CONCAT(armopt_registered_, __COUNTER__) = ::armopt::app::registerCommand(name, setup)
