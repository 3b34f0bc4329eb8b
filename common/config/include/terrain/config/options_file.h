#pragma once
// Component options are protobuf messages (proto2, defaults in the .proto) read from
// protobuf text files, and validated once at start-up against the ranges declared on
// their fields (see field_options.proto). Every error names the file, the line and the
// field path, e.g.
//   deploy/config/octree.pbtxt:12:3: field 'octree.resolution': 0 is below the minimum 0.005 [m]
#include <stdexcept>
#include <string>

#include <google/protobuf/message.h>

namespace terrain {
namespace config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads `path` into `options` (merged over the defaults) and validates it.
// Throws ConfigError on an unreadable file, a syntax error, an unknown field or a bad value.
void LoadTextFile(const std::string& path, google::protobuf::Message* options);

// As LoadTextFile, from text; `source_name` names it in errors.
void ParseText(const std::string& text, const std::string& source_name,
               google::protobuf::Message* options);

// Validates every field (set or default) against its declared range; throws ConfigError.
// Without location information the error names the source and the field path.
void Validate(const google::protobuf::Message& options, const std::string& source_name);

// The options as protobuf text, defaults included where `with_defaults` (for --print-config).
std::string ToText(const google::protobuf::Message& options, bool with_defaults = true);

template <typename OptionsT>
OptionsT LoadOptions(const std::string& path) {
  OptionsT options;
  LoadTextFile(path, &options);
  return options;
}

}  // namespace config
}  // namespace terrain
