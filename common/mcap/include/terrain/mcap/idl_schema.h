#pragma once
// The OMG IDL text of the project's wire types (idl/*.idl), embedded at build time, as
// self-contained MCAP schemas ("omgidl" encoding): the file defining a type with its #include
// lines replaced by the included files (each once, dependencies first).
#include <string>
#include <vector>

namespace terrain {
namespace mcap {

inline constexpr const char* kOmgIdlEncoding = "omgidl";
inline constexpr const char* kCdrEncoding = "cdr";

// The embedded files: name ("terrain_sensor.idl") and text as in idl/.
struct IdlFile {
  std::string name;
  std::string text;
};
const std::vector<IdlFile>& EmbeddedIdlFiles();

// Self-contained IDL that defines `type_name` ("terrain::msg::sensor::RgbdFrame" or
// "terrain::msg::sensor::RgbdFrame" with leading "::"). Throws std::invalid_argument if no
// embedded file defines that type.
std::string OmgIdlSchemaFor(const std::string& type_name);

// `text` with every `#include "x.idl"` line replaced by the text of x.idl (recursively, each
// file once). Throws std::invalid_argument naming a missing include.
std::string ResolveIncludes(const std::string& file_name);

}  // namespace mcap
}  // namespace terrain
