// mcloc: every capability of multicam_localization offline, from files, without ROS.
#include "command.hpp"

#include <iostream>

namespace {

void print_overview() {
  std::cout << "usage: mcloc <command> [options] [--json]\n\ncommands:\n";
  for (const auto& [name, spec] : mcl::tools::commands()) {
    std::string left = "  " + name;
    if (left.size() < 24) left.resize(24, ' ');
    std::cout << left << " " << spec.summary << "\n";
  }
  std::cout << "\n'mcloc <command> --help' describes one command.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" || std::string(argv[1]) == "help") {
    print_overview();
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  const auto& commands = mcl::tools::commands();
  const auto it = commands.find(name);
  if (it == commands.end()) {
    std::cerr << "mcloc: unknown command '" << name << "'\n\n";
    print_overview();
    return 2;
  }
  const auto& spec = it->second;
  const std::vector<std::string> rest(argv + 2, argv + argc);
  bool json = false;
  for (const auto& a : rest) json = json || a == "--json";
  try {
    const auto args = mcl::tools::parse_args(spec, rest);
    if (args.flag("help")) {
      std::cout << mcl::tools::command_help(spec);
      return 0;
    }
    return spec.run(args);
  } catch (const mcl::tools::UsageError& e) {
    std::cerr << "mcloc " << name << ": " << e.what() << "\n\n" << mcl::tools::command_help(spec);
    if (json) std::cout << nlohmann::json{{"ok", false}, {"error", e.what()}}.dump(2) << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "mcloc " << name << ": error: " << e.what() << "\n";
    if (json) std::cout << nlohmann::json{{"ok", false}, {"error", e.what()}}.dump(2) << std::endl;
    return 1;
  }
}
