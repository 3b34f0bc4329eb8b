#include "terrain/core/command_line.h"

#include <cstdlib>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "terrain/core/logging.h"
#include "terrain_version.h"

namespace terrain {

std::string VersionString() {
  return std::string("terrain ") + TERRAIN_VERSION + " (git " + TERRAIN_GIT_REVISION + ")";
}

CommandLine::CommandLine(std::string program, std::string description)
    : program_(std::move(program)), description_(std::move(description)) {
  AddFlag("help", "print this help and exit");
  AddFlag("version", "print the version and exit");
  AddOption("log-level", "LEVEL", "trace, debug, info, warn, error or off (env TERRAIN_LOG_LEVEL)");
}

void CommandLine::AddOption(const std::string& name, const std::string& value_name,
                            const std::string& help, const std::string& default_value) {
  if (!specs_.count(name)) order_.push_back(name);
  specs_[name] = Spec{value_name, help, default_value, false};
}

void CommandLine::AddRepeatedOption(const std::string& name, const std::string& value_name,
                                    const std::string& help) {
  if (!specs_.count(name)) order_.push_back(name);
  specs_[name] = Spec{value_name, help, "", true};
}

void CommandLine::AddFlag(const std::string& name, const std::string& help) {
  if (!specs_.count(name)) order_.push_back(name);
  specs_[name] = Spec{"", help, "", false};
}

void CommandLine::AllowPositional(const std::string& usage_name, const std::string& help) {
  positional_spec_ = std::make_pair(usage_name, help);
}

bool CommandLine::Parse(int argc, const char* const* argv) {
  log::InitFromEnvironment();
  auto fail = [this](const std::string& message) {
    std::cerr << program_ << ": " << message << "\n"
              << "Try '" << program_ << " --help'.\n";
    exit_code_ = 2;
    return false;
  };
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0 || arg == "--") {
      if (arg == "--") {
        for (++i; i < argc; ++i) positional_.push_back(argv[i]);
        break;
      }
      if (!positional_spec_) return fail("unexpected argument '" + arg + "'");
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::optional<std::string> inline_value;
    const auto eq = name.find('=');
    if (eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const auto it = specs_.find(name);
    if (it == specs_.end()) return fail("unknown option '--" + name + "'");
    const Spec& spec = it->second;
    if (spec.value_name.empty()) {
      if (inline_value) return fail("option '--" + name + "' takes no value");
      values_[name] = {"true"};
      continue;
    }
    std::string value;
    if (inline_value) {
      value = *inline_value;
    } else {
      if (i + 1 >= argc) return fail("option '--" + name + "' needs a value (" + spec.value_name + ")");
      value = argv[++i];
    }
    if (spec.repeated) {
      values_[name].push_back(value);
    } else {
      values_[name] = {value};
    }
  }
  if (Flag("help")) {
    std::cout << Usage();
    exit_code_ = 0;
    return false;
  }
  if (Flag("version")) {
    std::cout << program_ << " " << VersionString() << "\n";
    exit_code_ = 0;
    return false;
  }
  if (values_.count("log-level")) {
    try {
      log::SetLevel(log::ParseLevel(values_["log-level"].back()));
    } catch (const std::invalid_argument& e) {
      return fail(e.what());
    }
  }
  return true;
}

bool CommandLine::Has(const std::string& name) const {
  if (values_.count(name)) return true;
  const auto it = specs_.find(name);
  return it != specs_.end() && !it->second.default_value.empty();
}

std::string CommandLine::Get(const std::string& name) const {
  const auto v = values_.find(name);
  if (v != values_.end() && !v->second.empty()) return v->second.back();
  const auto it = specs_.find(name);
  if (it != specs_.end() && !it->second.default_value.empty()) return it->second.default_value;
  throw std::invalid_argument("missing required option --" + name);
}

std::string CommandLine::GetOr(const std::string& name, const std::string& fallback) const {
  return Has(name) ? Get(name) : fallback;
}

std::vector<std::string> CommandLine::GetAll(const std::string& name) const {
  const auto v = values_.find(name);
  return v == values_.end() ? std::vector<std::string>{} : v->second;
}

double CommandLine::GetDouble(const std::string& name) const {
  const std::string text = Get(name);
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0') {
    throw std::invalid_argument("option --" + name + ": '" + text + "' is not a number");
  }
  return value;
}

long long CommandLine::GetInt(const std::string& name) const {
  const std::string text = Get(name);
  char* end = nullptr;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end == nullptr || *end != '\0') {
    throw std::invalid_argument("option --" + name + ": '" + text + "' is not an integer");
  }
  return value;
}

bool CommandLine::Flag(const std::string& name) const {
  const auto v = values_.find(name);
  return v != values_.end() && !v->second.empty() && v->second.back() == "true";
}

std::string CommandLine::Usage() const {
  std::ostringstream out;
  out << "Usage: " << program_ << " [options]";
  if (positional_spec_) out << " " << positional_spec_->first;
  out << "\n\n" << description_ << "\n\nOptions:\n";
  for (const auto& name : order_) {
    const Spec& spec = specs_.at(name);
    std::string left = "  --" + name;
    if (!spec.value_name.empty()) left += " " + spec.value_name;
    out << left;
    if (left.size() < 28) out << std::string(28 - left.size(), ' ');
    else out << "\n" << std::string(28, ' ');
    out << spec.help;
    if (!spec.default_value.empty()) out << " (default: " << spec.default_value << ")";
    if (spec.repeated) out << " (repeatable)";
    out << "\n";
  }
  if (positional_spec_) {
    out << "\nArguments:\n  " << positional_spec_->first << "  " << positional_spec_->second << "\n";
  }
  return out.str();
}

}  // namespace terrain
