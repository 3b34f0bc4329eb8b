#pragma once
// MCAP records (https://mcap.dev/spec, major version 0) as plain structs, and the error type
// of the library. All integers on disk are little-endian; times are [ns] (log and publish time
// of a message, on whatever clock the writer used: the recorder uses the Unix epoch).
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace terrain {
namespace mcap {

using Timestamp = uint64_t;  // [ns]

// First and last 8 bytes of every MCAP file: 0x89 "MCAP" '0' "\r\n".
inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// "Schema", "Chunk", ... or "opcode 0x42" for an unknown one (used in error messages).
std::string OpcodeName(uint8_t opcode);

enum class Compression { kNone, kZstd, kLz4 };
// "" (none), "zstd", "lz4": the strings of the Chunk record.
const char* CompressionName(Compression compression);
// Accepts "none", "" , "zstd", "lz4"; throws std::invalid_argument naming the value.
Compression ParseCompression(const std::string& name);

// Thrown for every malformed, truncated or corrupted file and for I/O errors. The message
// names the file, the record and its byte offset, e.g.
//   "run.mcap: Chunk record at offset 4711: CRC mismatch of the uncompressed data
//    (stored 0x1234abcd, computed 0x9f00e1aa)".
class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Header {
  std::string profile;   // "" for our files (no ROS profile)
  std::string library;   // writer library and version
};

struct Schema {
  uint16_t id = 0;        // 1.. (0 is reserved for "no schema")
  std::string name;       // e.g. "terrain::msg::sensor::RgbdFrame"
  std::string encoding;   // e.g. "omgidl"
  std::string data;       // schema text (bytes)
};

struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  // e.g. "cdr"
  std::map<std::string, std::string> metadata;
};

// A message as read: `data` points into the reader's buffer and is valid only during the
// callback that received it.
struct MessageView {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  Timestamp log_time = 0;      // [ns]
  Timestamp publish_time = 0;  // [ns]
  const uint8_t* data = nullptr;
  size_t size = 0;             // [bytes]
  uint64_t chunk_offset = 0;   // file offset of the chunk holding the message (0: not in a chunk)
};

struct ChunkIndex {
  Timestamp message_start_time = 0;  // [ns]
  Timestamp message_end_time = 0;    // [ns]
  uint64_t chunk_start_offset = 0;   // file offset of the Chunk record's opcode [bytes]
  uint64_t chunk_length = 0;         // whole Chunk record incl. opcode and length [bytes]
  std::map<uint16_t, uint64_t> message_index_offsets;  // channel id -> file offset
  uint64_t message_index_length = 0;  // bytes of the Message Index records after the chunk
  std::string compression;            // "", "zstd", "lz4"
  uint64_t compressed_size = 0;       // [bytes]
  uint64_t uncompressed_size = 0;     // [bytes]
};

struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  Timestamp message_start_time = 0;  // [ns], 0 without messages
  Timestamp message_end_time = 0;    // [ns]
  std::map<uint16_t, uint64_t> channel_message_counts;
};

// Everything the summary section holds (as read, or as the writer wrote it).
struct Summary {
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::vector<ChunkIndex> chunk_indexes;
  std::optional<Statistics> statistics;
};

}  // namespace mcap
}  // namespace terrain
