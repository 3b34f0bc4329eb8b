#pragma once
// Levelled, thread-safe logging to stderr: "<time> <LEVEL> [<component>] message".
//
//   terrain::log::Info("octree") << "integrated frame " << index;
//
// The level is process-wide: set it from options (`--log-level`) or the TERRAIN_LOG_LEVEL
// environment variable (trace, debug, info, warn, error, off). The default is info.
#include <sstream>
#include <string>

namespace terrain {
namespace log {

enum class Level { kTrace = 0, kDebug = 1, kInfo = 2, kWarn = 3, kError = 4, kOff = 5 };

// Parses "trace" ... "off" (case-insensitive); throws std::invalid_argument naming the value.
Level ParseLevel(const std::string& name);
const char* LevelName(Level level);

void SetLevel(Level level);
Level GetLevel();
bool Enabled(Level level);
// Applies TERRAIN_LOG_LEVEL when set; an invalid value is reported and ignored.
void InitFromEnvironment();

// One log line; written when it goes out of scope, if its level is enabled.
class Line {
 public:
  Line(Level level, std::string component);
  Line(const Line&) = delete;
  Line& operator=(const Line&) = delete;
  Line(Line&&) = default;
  ~Line();

  template <typename T>
  Line& operator<<(const T& value) {
    if (enabled_) stream_ << value;
    return *this;
  }

 private:
  Level level_;
  bool enabled_;
  std::string component_;
  std::ostringstream stream_;
};

inline Line Trace(const std::string& component) { return Line(Level::kTrace, component); }
inline Line Debug(const std::string& component) { return Line(Level::kDebug, component); }
inline Line Info(const std::string& component) { return Line(Level::kInfo, component); }
inline Line Warn(const std::string& component) { return Line(Level::kWarn, component); }
inline Line Error(const std::string& component) { return Line(Level::kError, component); }

}  // namespace log
}  // namespace terrain
