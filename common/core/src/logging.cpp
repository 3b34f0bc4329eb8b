#include "terrain/core/logging.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <mutex>
#include <stdexcept>

namespace terrain {
namespace log {
namespace {

std::atomic<int> g_level{static_cast<int>(Level::kInfo)};
std::mutex g_output_mutex;

std::string ToLower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

Level ParseLevel(const std::string& name) {
  const std::string n = ToLower(name);
  if (n == "trace") return Level::kTrace;
  if (n == "debug") return Level::kDebug;
  if (n == "info") return Level::kInfo;
  if (n == "warn" || n == "warning") return Level::kWarn;
  if (n == "error") return Level::kError;
  if (n == "off" || n == "none") return Level::kOff;
  throw std::invalid_argument("unknown log level '" + name +
                              "' (expected trace, debug, info, warn, error or off)");
}

const char* LevelName(Level level) {
  switch (level) {
    case Level::kTrace: return "TRACE";
    case Level::kDebug: return "DEBUG";
    case Level::kInfo: return "INFO";
    case Level::kWarn: return "WARN";
    case Level::kError: return "ERROR";
    case Level::kOff: return "OFF";
  }
  return "?";
}

void SetLevel(Level level) { g_level.store(static_cast<int>(level)); }
Level GetLevel() { return static_cast<Level>(g_level.load()); }
bool Enabled(Level level) {
  return level != Level::kOff && static_cast<int>(level) >= g_level.load();
}

void InitFromEnvironment() {
  const char* value = std::getenv("TERRAIN_LOG_LEVEL");
  if (value == nullptr || *value == '\0') return;
  try {
    SetLevel(ParseLevel(value));
  } catch (const std::invalid_argument& e) {
    Warn("log") << "ignoring TERRAIN_LOG_LEVEL: " << e.what();
  }
}

Line::Line(Level level, std::string component)
    : level_(level), enabled_(Enabled(level)), component_(std::move(component)) {}

Line::~Line() {
  if (!enabled_) return;
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const auto millis =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm local{};
  localtime_r(&seconds, &local);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%H:%M:%S", &local);
  char line_start[64];
  std::snprintf(line_start, sizeof(line_start), "%s.%03d %-5s", stamp, static_cast<int>(millis),
                LevelName(level_));
  std::lock_guard<std::mutex> lock(g_output_mutex);
  std::cerr << line_start << " [" << component_ << "] " << stream_.str() << '\n';
}

}  // namespace log
}  // namespace terrain
