#include "scanner.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace terrain {
namespace mcap {
namespace internal {

void ReadExactly(int fd, const std::string& path, uint64_t offset, void* out, size_t size,
                 const std::string& what) {
  auto* p = static_cast<uint8_t*>(out);
  size_t done = 0;
  while (done < size) {
    const ssize_t n = pread(fd, p + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0) {
      if (errno == EINTR) continue;
      throw McapError(path + ": read error at offset " + std::to_string(offset + done) + " (" +
                      what + "): " + std::strerror(errno));
    }
    if (n == 0) {
      throw McapError(path + ": truncated: " + what + " needs " + std::to_string(size) +
                      " bytes at offset " + std::to_string(offset) + ", the file ends at " +
                      std::to_string(offset + done));
    }
    done += static_cast<size_t>(n);
  }
}

std::string RecordContext(const std::string& path, uint8_t opcode, uint64_t offset) {
  return path + ": " + OpcodeName(opcode) + " record at offset " + std::to_string(offset);
}

bool RecordScanner::Next(RecordRef* record) {
  if (position_ == file_size_) return false;
  if (file_size_ - position_ < 9) {
    throw McapError(path_ + ": truncated: " + std::to_string(file_size_ - position_) +
                    " bytes at offset " + std::to_string(position_) +
                    " are too few for a record header (9 bytes)");
  }
  uint8_t head[9];
  ReadExactly(fd_, path_, position_, head, 9, "record header");
  record->opcode = head[0];
  std::memcpy(&record->length, head + 1, 8);
  record->offset = position_;
  if (record->length > file_size_ - position_ - 9) {
    throw McapError(RecordContext(path_, record->opcode, position_) + ": truncated: length " +
                    std::to_string(record->length) + " runs past the end of the file (" +
                    std::to_string(file_size_ - position_ - 9) + " bytes left)");
  }
  buffer_.resize(static_cast<size_t>(record->length));
  ReadExactly(fd_, path_, position_ + 9, buffer_.data(), buffer_.size(),
              OpcodeName(record->opcode) + " record");
  record->content = buffer_.data();
  crc_ = Crc32Update(crc_, head, 9);
  crc_ = Crc32Update(crc_, buffer_.data(), buffer_.size());
  position_ += 9 + record->length;
  return true;
}

void DecodeChunk(const std::string& path, const RecordRef& record, DecodedChunk* chunk) {
  const std::string context = RecordContext(path, record.opcode, record.offset);
  Decoder d(record.content, static_cast<size_t>(record.length), context);
  chunk->header = DecodeChunkHeader(d);
  Decompress(chunk->header.compression, chunk->header.records,
             static_cast<size_t>(chunk->header.records_size), chunk->header.uncompressed_size,
             &chunk->records, context);
  if (chunk->header.uncompressed_crc != 0) {
    const uint32_t crc = Crc32Update(0, chunk->records.data(), chunk->records.size());
    if (crc != chunk->header.uncompressed_crc) {
      char buffer[128];
      std::snprintf(buffer, sizeof(buffer), "CRC mismatch of the uncompressed records (stored 0x%08x, computed 0x%08x)",
                    chunk->header.uncompressed_crc, crc);
      throw McapError(context + ": " + buffer);
    }
  }
}

void ForEachChunkRecord(const std::string& context, const std::vector<uint8_t>& records,
                        const std::function<void(uint8_t, uint64_t, const uint8_t*, uint64_t)>& visit) {
  uint64_t pos = 0;
  const uint64_t size = records.size();
  while (pos < size) {
    if (size - pos < 9) {
      throw McapError(context + ": record at byte " + std::to_string(pos) +
                      " of the chunk data is cut short (" + std::to_string(size - pos) + " bytes)");
    }
    const uint8_t opcode = records[pos];
    uint64_t length;
    std::memcpy(&length, records.data() + pos + 1, 8);
    if (length > size - pos - 9) {
      throw McapError(context + ": " + OpcodeName(opcode) + " record at byte " + std::to_string(pos) +
                      " of the chunk data has length " + std::to_string(length) +
                      ", beyond the chunk's end");
    }
    visit(opcode, pos, records.data() + pos + 9, length);
    pos += 9 + length;
  }
}

MessageHeader DecodeMessage(const std::string& context, const uint8_t* content, uint64_t length) {
  Decoder d(content, static_cast<size_t>(length), context);
  MessageHeader m;
  m.channel_id = d.U16();
  m.sequence = d.U32();
  m.log_time = d.U64();
  m.publish_time = d.U64();
  m.size = d.remaining();
  m.data = d.Take(m.size, "data");
  return m;
}

void DecodeMessageIndex(const std::string& context, const uint8_t* content, uint64_t length,
                        uint16_t* channel_id, std::vector<std::pair<Timestamp, uint64_t>>* entries) {
  Decoder d(content, static_cast<size_t>(length), context);
  *channel_id = d.U16();
  const uint32_t bytes = d.U32();
  if (bytes % 16 != 0) d.Fail("message index entries take " + std::to_string(bytes) + " bytes, not a multiple of 16");
  Decoder inner(d.Take(bytes, "records"), bytes, context);
  entries->clear();
  while (inner.remaining() > 0) {
    const Timestamp t = inner.U64();
    entries->emplace_back(t, inner.U64());
  }
}

}  // namespace internal
}  // namespace mcap
}  // namespace terrain
