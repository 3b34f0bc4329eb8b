#pragma once
// Internal: sequential record reading over a file descriptor, with the running CRC of every
// byte read, and chunk decoding. Shared by Reader and Recover.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "format.h"

namespace terrain {
namespace mcap {
namespace internal {

// Reads exactly `size` bytes at `offset`; throws McapError naming `what` when the file is
// shorter ("truncated") or on an I/O error.
void ReadExactly(int fd, const std::string& path, uint64_t offset, void* out, size_t size,
                 const std::string& what);

struct RecordRef {
  uint8_t opcode = 0;
  uint64_t offset = 0;          // of the opcode byte
  uint64_t length = 0;          // content length
  const uint8_t* content = nullptr;
  uint64_t end() const { return offset + 9 + length; }
};

// "<path>: <Name> record at offset <offset>"
std::string RecordContext(const std::string& path, uint8_t opcode, uint64_t offset);

class RecordScanner {
 public:
  // Starts at `position`; `crc` is the CRC of the bytes before it.
  RecordScanner(int fd, std::string path, uint64_t file_size, uint64_t position, uint32_t crc)
      : fd_(fd), path_(std::move(path)), file_size_(file_size), position_(position), crc_(crc) {}
  // Reads the record at position(). Returns false exactly at the end of the file; throws
  // McapError on a record cut short.
  bool Next(RecordRef* record);
  uint64_t position() const { return position_; }
  uint32_t crc() const { return crc_; }  // CRC of every byte before position()

 private:
  int fd_;
  std::string path_;
  uint64_t file_size_;
  uint64_t position_;
  uint32_t crc_;
  std::vector<uint8_t> buffer_;
};

// A decoded chunk: header fields and its uncompressed records (CRC checked when stored).
struct DecodedChunk {
  ChunkHeader header;
  std::vector<uint8_t> records;  // uncompressed
};
// Decodes, decompresses and CRC-checks a Chunk record; throws McapError naming the chunk.
void DecodeChunk(const std::string& path, const RecordRef& record, DecodedChunk* chunk);
// Calls `visit(opcode, offset_in_chunk, content, length)` for each record inside the chunk;
// throws McapError on a record that does not fit.
void ForEachChunkRecord(const std::string& context, const std::vector<uint8_t>& records,
                        const std::function<void(uint8_t, uint64_t, const uint8_t*, uint64_t)>& visit);

struct MessageHeader {
  uint16_t channel_id;
  uint32_t sequence;
  Timestamp log_time;
  Timestamp publish_time;
  const uint8_t* data;
  size_t size;
};
MessageHeader DecodeMessage(const std::string& context, const uint8_t* content, uint64_t length);

// Message Index content: channel id and (log time, offset) entries.
void DecodeMessageIndex(const std::string& context, const uint8_t* content, uint64_t length,
                        uint16_t* channel_id, std::vector<std::pair<Timestamp, uint64_t>>* entries);

}  // namespace internal
}  // namespace mcap
}  // namespace terrain
