#pragma once
// `terrain-recorder info`: what a recording holds, the way `ros2 bag info` shows it.
#include <cstdint>
#include <string>
#include <vector>

namespace terrain {
namespace recorder {

struct TopicInfoLine {
  std::string topic;
  std::string type;            // schema name
  std::string encoding;        // message encoding
  std::string qos_profile;     // from the channel metadata
  uint64_t count = 0;
  uint64_t bytes = 0;          // payload bytes [bytes] (0 when not scanned)
  double rate_hz = 0;          // count / duration [Hz]
};

struct BagInfo {
  std::string path;
  uint64_t file_size = 0;          // [bytes]
  std::string library;
  uint64_t start_time = 0;         // [ns]
  uint64_t end_time = 0;           // [ns]
  double duration_s = 0;           // [s]
  uint64_t messages = 0;
  uint64_t chunks = 0;
  std::string compression;         // "none", "zstd", "lz4" or "mixed"
  uint64_t uncompressed_bytes = 0; // chunk records before compression [bytes]
  uint64_t compressed_bytes = 0;   // [bytes]
  bool validated = false;          // every record and CRC checked (full scan)
  std::vector<TopicInfoLine> topics;
};

// Reads the summary; with `full_scan` also reads every message (payload sizes) and validates
// every CRC. Throws mcap::McapError on a bad file.
BagInfo ReadBagInfo(const std::string& path, bool full_scan = true);
std::string FormatBagInfo(const BagInfo& info);
// "12.3 MiB".
std::string FormatBytes(uint64_t bytes);

}  // namespace recorder
}  // namespace terrain
