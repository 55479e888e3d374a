#include "command.hpp"

#include <fstream>
#include <iostream>
#include <sstream>

namespace mcl::tools {
namespace {

std::map<std::string, CommandSpec>& registry() {
  static std::map<std::string, CommandSpec> commands;
  return commands;
}

const OptionSpec* find_option(const CommandSpec& spec, const std::string& name) {
  for (const auto& o : spec.options) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

void print_human(const nlohmann::json& j, int indent, std::ostream& out) {
  const std::string pad(static_cast<size_t>(indent) * 2, ' ');
  for (auto it = j.begin(); it != j.end(); ++it) {
    const bool nested = it->is_object() || (it->is_array() && !it->empty() && (it->front().is_object()));
    if (nested) {
      out << pad << it.key() << ":\n";
      if (it->is_object()) {
        print_human(*it, indent + 1, out);
      } else {
        for (const auto& e : *it) {
          out << pad << "  -\n";
          print_human(e, indent + 2, out);
        }
      }
    } else {
      out << pad << it.key() << ": " << (it->is_string() ? it->get<std::string>() : it->dump()) << "\n";
    }
  }
}

}  // namespace

std::string ParsedArgs::get(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end() || it->second.empty()) return fallback;
  return it->second.back();
}

std::string ParsedArgs::require(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end() || it->second.empty()) throw UsageError("missing required option --" + name);
  return it->second.back();
}

double ParsedArgs::get_double(const std::string& name, double fallback) const {
  if (!has(name)) return fallback;
  const std::string v = get(name);
  try {
    size_t used = 0;
    const double d = std::stod(v, &used);
    if (used != v.size()) throw std::invalid_argument(v);
    return d;
  } catch (const std::exception&) {
    throw UsageError("--" + name + " expects a number, got '" + v + "'");
  }
}

long ParsedArgs::get_int(const std::string& name, long fallback) const {
  if (!has(name)) return fallback;
  const std::string v = get(name);
  try {
    size_t used = 0;
    const long i = std::stol(v, &used);
    if (used != v.size()) throw std::invalid_argument(v);
    return i;
  } catch (const std::exception&) {
    throw UsageError("--" + name + " expects an integer, got '" + v + "'");
  }
}

std::vector<std::string> ParsedArgs::get_all(const std::string& name) const {
  const auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

bool register_command(CommandSpec spec) {
  spec.options.push_back({"json", "", "print the result as one JSON object"});
  spec.options.push_back({"help", "", "show this help"});
  const std::string name = spec.name;
  registry()[name] = std::move(spec);
  return true;
}

const std::map<std::string, CommandSpec>& commands() { return registry(); }

ParsedArgs parse_args(const CommandSpec& spec, const std::vector<std::string>& argv) {
  ParsedArgs parsed;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& token = argv[i];
    if (token.rfind("--", 0) != 0 || token == "--") {
      parsed.positional_.push_back(token);
      continue;
    }
    std::string name = token.substr(2);
    std::optional<std::string> inline_value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const OptionSpec* option = find_option(spec, name);
    if (!option) throw UsageError("unknown option --" + name + " for 'mcloc " + spec.name + "'");
    auto& values = parsed.values_[name];
    if (option->value_name.empty()) {
      if (inline_value) throw UsageError("option --" + name + " takes no value");
      continue;
    }
    if (inline_value) {
      values.push_back(*inline_value);
      continue;
    }
    if (option->multi) {
      size_t taken = 0;
      while (i + 1 < argv.size() && argv[i + 1].rfind("--", 0) != 0) {
        values.push_back(argv[++i]);
        ++taken;
      }
      if (taken == 0) throw UsageError("option --" + name + " needs at least one " + option->value_name);
      continue;
    }
    if (i + 1 >= argv.size()) throw UsageError("option --" + name + " needs a value (" + option->value_name + ")");
    values.push_back(argv[++i]);
  }
  return parsed;
}

std::string command_help(const CommandSpec& spec) {
  std::ostringstream out;
  out << "usage: mcloc " << spec.name << " " << spec.usage << "\n\n" << spec.summary << "\n\noptions:\n";
  for (const auto& o : spec.options) {
    std::string left = "  --" + o.name + (o.value_name.empty() ? "" : " " + o.value_name + (o.multi ? "..." : ""));
    if (left.size() < 30) left.resize(30, ' ');
    out << left << " " << o.help << "\n";
  }
  return out.str();
}

void emit(const ParsedArgs& args, const nlohmann::json& result) {
  if (args.json()) {
    std::cout << result.dump(2) << std::endl;
  } else {
    print_human(result, 0, std::cout);
  }
}

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json read_json_file(const std::string& path) {
  try {
    return nlohmann::json::parse(read_text_file(path));
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error("'" + path + "' is not valid JSON: " + e.what());
  }
}

}  // namespace mcl::tools
