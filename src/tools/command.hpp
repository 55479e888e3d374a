// mcloc's subcommand registry and option parser. Each src/tools/cmd_*.cpp registers one
// subcommand with MCLOC_COMMAND; mcloc.cpp dispatches.
#pragma once

#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mcl::tools {

// Wrong command-line usage: mcloc prints the message and the subcommand's usage, exits 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;        // without the leading "--"
  std::string value_name;  // empty: a flag without value
  std::string help;
  bool multi = false;  // takes every following token up to the next "--option"
};

class ParsedArgs {
 public:
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  bool flag(const std::string& name) const { return has(name); }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  std::string require(const std::string& name) const;
  double get_double(const std::string& name, double fallback) const;
  long get_int(const std::string& name, long fallback) const;
  std::vector<std::string> get_all(const std::string& name) const;
  const std::vector<std::string>& positional() const { return positional_; }
  bool json() const { return flag("json"); }

 private:
  friend ParsedArgs parse_args(const struct CommandSpec&, const std::vector<std::string>&);
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
};

struct CommandSpec {
  std::string name;
  std::string summary;
  std::string usage;  // e.g. "--camera cam.yaml --points pts.json [--json]"
  std::vector<OptionSpec> options;
  std::function<int(const ParsedArgs&)> run;
};

// Adds --json and --help to the spec's options. Returns true (for static registration).
bool register_command(CommandSpec spec);
const std::map<std::string, CommandSpec>& commands();
ParsedArgs parse_args(const CommandSpec& spec, const std::vector<std::string>& argv);
std::string command_help(const CommandSpec& spec);

// Prints `result` as pretty JSON with --json, otherwise as indented "key: value" lines.
void emit(const ParsedArgs& args, const nlohmann::json& result);
// Reads a whole file; throws std::runtime_error naming the file.
std::string read_text_file(const std::string& path);
nlohmann::json read_json_file(const std::string& path);

}  // namespace mcl::tools

#define MCLOC_CONCAT_INNER(a, b) a##b
#define MCLOC_CONCAT(a, b) MCLOC_CONCAT_INNER(a, b)
// Registers a subcommand at static-initialization time (the tool's sources are linked directly
// into the executable, so nothing is dropped by the linker).
#define MCLOC_COMMAND(...) \
  static const bool MCLOC_CONCAT(mcloc_registered_, __LINE__) = ::mcl::tools::register_command(__VA_ARGS__)
