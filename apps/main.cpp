// armopt: dynamics, trajectory optimization and identification of serial arms.
// `armopt --help` lists the commands; `armopt <command> --help` describes each option.
#include "armopt/app/command.hpp"

#include <algorithm>
#include <exception>
#include <iostream>
#include <map>

int main(int argc, char** argv) {
  CLI::App app{"armopt: dynamics, trajectory optimization and identification of serial robot arms", "armopt"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "armopt 0.1.0");
  armopt::app::GlobalOptions global;
  auto& registry = armopt::app::commandRegistry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<const CLI::App*, std::function<int()>> runners;
  for (auto& entry : registry) {
    auto run = entry.setup(app, global);
    runners[app.get_subcommand(entry.name)] = std::move(run);
  }
  std::string command = "armopt";
  // One line on stderr: newlines inside a message become spaces.
  auto oneLine = [](std::string msg) {
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    while (!msg.empty() && msg.back() == ' ') msg.pop_back();
    return msg;
  };
  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      // One line: what is wrong, and where to look. The subcommand being parsed (if any) is
      // already among the parsed ones when its own options fail.
      std::string where = "armopt";
      const auto subs = app.get_subcommands();
      if (!subs.empty()) {
        where += " " + subs.front()->get_name();
      } else if (argc > 1 && argv[1][0] != '-') {
        // CLI11 would only say that a subcommand is required.
        std::string known;
        for (const auto& entry : registry) known += (known.empty() ? "" : ", ") + entry.name;
        std::cerr << "armopt: unknown command '" << argv[1] << "' (commands: " << known << "; see armopt --help)"
                  << std::endl;
        return 2;
      }
      std::cerr << where << ": " << oneLine(e.what()) << " (see " << where << " --help)" << std::endl;
      return e.get_exit_code() == 0 ? 2 : e.get_exit_code();
    }
    for (const auto* sub : app.get_subcommands()) {
      command = "armopt " + sub->get_name();
      return runners.at(sub)();
    }
  } catch (const std::exception& e) {
    std::cerr << command << ": " << oneLine(e.what()) << std::endl;
    return 1;
  } catch (...) {
    std::cerr << command << ": unknown error" << std::endl;
    return 1;
  }
  return 1;
}
