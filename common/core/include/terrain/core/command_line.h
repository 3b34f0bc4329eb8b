#pragma once
// A small command-line parser shared by every executable: named options with help text,
// `--help` and `--version` built in, errors that name the offending argument.
//
//   terrain::CommandLine cli("terrain-ingest", "Publishes RGB-D frames over DDS.");
//   cli.AddOption("dataset", "DIR", "TUM-layout dataset directory");
//   cli.AddFlag("max-rate", "publish as fast as subscribers take frames");
//   if (!cli.Parse(argc, argv)) return cli.exit_code();   // printed help/version or an error
//   std::string dir = cli.Get("dataset");
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace terrain {

class CommandLine {
 public:
  CommandLine(std::string program, std::string description);

  // --name VALUE (or --name=VALUE); `default_value` empty means "no default".
  void AddOption(const std::string& name, const std::string& value_name, const std::string& help,
                 const std::string& default_value = "");
  // Like AddOption, but may be given several times; Get returns the last, GetAll every value.
  void AddRepeatedOption(const std::string& name, const std::string& value_name,
                         const std::string& help);
  // --name (boolean).
  void AddFlag(const std::string& name, const std::string& help);
  // Accept positional arguments (named in the usage line).
  void AllowPositional(const std::string& usage_name, const std::string& help);

  // Returns false if the program should exit now: after --help / --version (exit_code 0) or
  // after a usage error, which is printed to stderr (exit_code 2).
  bool Parse(int argc, const char* const* argv);
  int exit_code() const { return exit_code_; }

  bool Has(const std::string& name) const;  // given, or has a default
  std::string Get(const std::string& name) const;  // throws std::invalid_argument if absent
  std::string GetOr(const std::string& name, const std::string& fallback) const;
  std::vector<std::string> GetAll(const std::string& name) const;
  // Numeric accessors throw std::invalid_argument naming the option on a malformed value.
  double GetDouble(const std::string& name) const;
  long long GetInt(const std::string& name) const;
  bool Flag(const std::string& name) const;
  const std::vector<std::string>& positional() const { return positional_; }

  std::string Usage() const;

 private:
  struct Spec {
    std::string value_name;  // empty for flags
    std::string help;
    std::string default_value;
    bool repeated = false;
  };
  std::string program_;
  std::string description_;
  std::map<std::string, Spec> specs_;
  std::vector<std::string> order_;
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
  std::optional<std::pair<std::string, std::string>> positional_spec_;
  int exit_code_ = 0;
};

// "terrain 0.1.0 (git abc1234)".
std::string VersionString();

}  // namespace terrain
