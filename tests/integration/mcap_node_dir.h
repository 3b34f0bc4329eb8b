#pragma once
// The Node.js checks of tests/integration/mcap_node (the MCAP project's reader, Foxglove's
// decoders) in TERRAIN_MCAP_NODE_DIR (build/mcap_node, set by CMake): the scripts copied there
// and the locked npm packages installed on the first run (or when package.json changed).
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "terrain/testing/process.h"

namespace terrain {
namespace testing {

// The directory, ready to `node DIR/check.mjs ...`; "" with `*error` set when Node.js / npm are
// missing or the install failed.
inline std::string PrepareMcapNodeDir(std::string* error) {
  const char* dir_env = std::getenv("TERRAIN_MCAP_NODE_DIR");
  if (dir_env == nullptr) {
    *error = "TERRAIN_MCAP_NODE_DIR is set by CMake";
    return "";
  }
  const std::string dir = dir_env;
  std::string out, err;
  if (RunCommand({"/bin/sh", "-c", "command -v node && command -v npm"}, &out, &err) != 0) {
    *error = "Node.js and npm are needed (deploy/install-deps.sh installs them)";
    return "";
  }
  const std::string source = SourceDir() + "/tests/integration/mcap_node";
  auto read = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  // Installed for this package.json already? (Removed again when an install fails.)
  const bool current = read(dir + "/package.json") == read(source + "/package.json");
  if (RunCommand({"/bin/sh", "-c",
                  "mkdir -p '" + dir + "' && cp '" + source + "/check.mjs' '" + source +
                      "/foxglove_check.mjs' '" + dir + "/'"},
                 &out, &err) != 0) {
    *error = err;
    return "";
  }
  struct stat st;
  if (!current || stat((dir + "/node_modules/protobufjs").c_str(), &st) != 0) {
    if (RunCommand(
            {"/bin/sh", "-c",
             "cd '" + dir + "' && cp '" + source + "/package.json' '" + source +
                 "/package-lock.json' . && npm install --no-audit --no-fund --loglevel=error"},
            &out, &err, std::chrono::seconds(600)) != 0) {
      std::remove((dir + "/package.json").c_str());  // install again next time
      *error = out + err;
      return "";
    }
  }
  return dir;
}

}  // namespace testing
}  // namespace terrain
