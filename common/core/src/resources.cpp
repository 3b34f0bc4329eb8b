#include "terrain/core/resources.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace terrain {
namespace {

std::filesystem::path ExecutableDirectory() {
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return {};
  return exe.parent_path();
}

}  // namespace

std::string ShareDirectory() {
  if (const char* env = std::getenv("TERRAIN_SHARE_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return (ExecutableDirectory().parent_path() / "share" / "terrain").lexically_normal().string();
}

std::string ResourcePath(const std::string& relative) { return ShareDirectory() + "/" + relative; }

}  // namespace terrain
