#include "fuzz_support.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "terrain/core/logging.h"

namespace terrain {
namespace fuzz {
namespace fs = std::filesystem;

const std::string& ScratchDirectory() {
  // Never destroyed: the exit handler below needs it after static destructors have run.
  static const std::string* dir = [] {
    std::string base;
    if (const char* env = std::getenv("TERRAIN_FUZZ_TMPDIR")) {
      base = env;
    } else if (fs::is_directory("/dev/shm")) {
      base = "/dev/shm";
    } else if (const char* tmp = std::getenv("TMPDIR")) {
      base = tmp;
    } else {
      base = "/tmp";
    }
    const fs::path p = fs::path(base) / ("terrain_fuzz_" + std::to_string(::getpid()));
    std::error_code ec;
    fs::create_directories(p, ec);
    if (ec) {
      std::fprintf(stderr, "fuzz harness: cannot create %s: %s\n", p.c_str(), ec.message().c_str());
      std::abort();
    }
    return new std::string(p.string());
  }();
  static const bool cleanup = [] {
    // Best effort: the directory goes when the fuzzer exits normally.
    std::atexit([] {
      std::error_code ignored;
      fs::remove_all(*dir, ignored);
    });
    return true;
  }();
  (void)cleanup;
  return *dir;
}

std::string WriteScratchFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = (fs::path(ScratchDirectory()) / name).string();
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (size > 0) out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

std::string WriteScratchFile(const std::string& name, const std::string& bytes) {
  return WriteScratchFile(name, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
}

void ClearScratchDirectory() {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(ScratchDirectory(), ec)) {
    fs::remove_all(entry.path(), ec);
  }
}

std::string SourcePath(const std::string& relative) {
  const char* env = std::getenv("TERRAIN_SOURCE_DIR");
  const std::string root = env != nullptr ? std::string(env) : std::string(TERRAIN_SOURCE_DIR);
  return (fs::path(root) / relative).string();
}

void QuietLogging() { log::SetLevel(log::Level::kError); }

}  // namespace fuzz
}  // namespace terrain
