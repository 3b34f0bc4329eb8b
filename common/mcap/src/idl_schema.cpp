#include "terrain/mcap/idl_schema.h"

#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

namespace terrain {
namespace mcap {
namespace {

const IdlFile& FindFile(const std::string& name) {
  for (const IdlFile& file : EmbeddedIdlFiles()) {
    if (file.name == name) return file;
  }
  throw std::invalid_argument("IDL file '" + name + "' is not embedded");
}

void Append(const std::string& name, std::set<std::string>* done, std::string* out) {
  if (!done->insert(name).second) return;
  static const std::regex kInclude(R"(^\s*#\s*include\s*[<"]([^">]+)[">])");
  std::istringstream lines(FindFile(name).text);
  std::string body;
  std::string line;
  while (std::getline(lines, line)) {
    std::smatch match;
    if (std::regex_search(line, match, kInclude)) {
      Append(match[1].str(), done, out);  // dependencies first
      continue;
    }
    body += line;
    body += '\n';
  }
  *out += "// ---- " + name + "\n" + body;
}

}  // namespace

std::string ResolveIncludes(const std::string& file_name) {
  std::set<std::string> done;
  std::string out;
  Append(file_name, &done, &out);
  return out;
}

std::string OmgIdlSchemaFor(const std::string& type_name) {
  std::string name = type_name;
  if (name.rfind("::", 0) == 0) name = name.substr(2);
  const auto last = name.rfind("::");
  if (last == std::string::npos) throw std::invalid_argument("type '" + type_name + "' has no module");
  const std::string type = name.substr(last + 2);
  const std::string scope = name.substr(0, last);
  const auto module_pos = scope.rfind("::");
  const std::string module = module_pos == std::string::npos ? scope : scope.substr(module_pos + 2);
  const std::regex module_re("module\\s+" + module + "\\s*\\{");
  const std::regex type_re("(struct|enum|union)\\s+" + type + "\\s*\\{");
  for (const IdlFile& file : EmbeddedIdlFiles()) {
    if (std::regex_search(file.text, module_re) && std::regex_search(file.text, type_re)) {
      return ResolveIncludes(file.name);
    }
  }
  throw std::invalid_argument("no embedded IDL file defines type '" + type_name + "'");
}

}  // namespace mcap
}  // namespace terrain
