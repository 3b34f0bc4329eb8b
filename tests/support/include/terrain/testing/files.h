#pragma once
// Files of tests: scratch directories under the test's own temporary directory (CMake sets
// TEST_TMPDIR per test binary, GoogleTest's TempDir() honours it), and text files.
#include <filesystem>
#include <string>

namespace terrain {
namespace testing {

// <TempDir()>/<name>_<pid>, emptied: removed if it exists, then created (create = true) or
// left absent for the code under test to create (create = false).
std::filesystem::path FreshTempDir(const std::string& name, bool create = true);

// Writes `text` to `path` (truncating); throws std::runtime_error naming the path on failure.
void WriteTextFile(const std::filesystem::path& path, const std::string& text);

// The whole content of `path`; throws std::runtime_error naming the path when unreadable.
std::string ReadTextFile(const std::filesystem::path& path);

}  // namespace testing
}  // namespace terrain
