#pragma once
// Internal: little-endian encoding / bounds-checked decoding of MCAP fields, CRC-32, chunk
// compression, and the serialisation of records shared by the writer and the recovery.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "terrain/core/atomic_file.h"
#include "terrain/mcap/records.h"

namespace terrain {
namespace mcap {
namespace internal {

// CRC-32 (ISO-HDLC, as zlib and the MCAP spec): Crc32Update(0, data, n) is the CRC of data.
uint32_t Crc32Update(uint32_t crc, const void* data, size_t size);

// Appends little-endian fields to a byte buffer.
class Encoder {
 public:
  explicit Encoder(std::vector<uint8_t>* out) : out_(out) {}
  void U8(uint8_t v) { out_->push_back(v); }
  void U16(uint16_t v) { Raw(&v, 2); }
  void U32(uint32_t v) { Raw(&v, 4); }
  void U64(uint64_t v) { Raw(&v, 8); }
  void Raw(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    out_->insert(out_->end(), p, p + size);
  }
  void String(const std::string& s) {
    U32(static_cast<uint32_t>(s.size()));
    Raw(s.data(), s.size());
  }
  void StringMap(const std::map<std::string, std::string>& map);
  void U16U64Map(const std::map<uint16_t, uint64_t>& map);
  // Record framing: opcode, uint64 length placeholder; EndRecord fills the length.
  size_t BeginRecord(Opcode opcode);
  void EndRecord(size_t begin);

 private:
  std::vector<uint8_t>* out_;
};
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "MCAP encoding assumes a little-endian host");

// Reads fields from a record's content; every read is bounds-checked and a failure throws
// McapError naming `context` (e.g. "run.mcap: Channel record at offset 123").
class Decoder {
 public:
  Decoder(const uint8_t* data, size_t size, std::string context)
      : data_(data), size_(size), context_(std::move(context)) {}
  uint8_t U8() { return Fixed<uint8_t>("uint8"); }
  uint16_t U16() { return Fixed<uint16_t>("uint16"); }
  uint32_t U32() { return Fixed<uint32_t>("uint32"); }
  uint64_t U64() { return Fixed<uint64_t>("uint64"); }
  std::string String(const char* field);
  // uint32-length-prefixed bytes, returned as pointer into the buffer.
  const uint8_t* Bytes32(const char* field, uint32_t* size);
  std::map<std::string, std::string> StringMap(const char* field);
  std::map<uint16_t, uint64_t> U16U64Map(const char* field);
  const uint8_t* Take(size_t n, const char* field);
  size_t remaining() const { return size_ - pos_; }
  size_t position() const { return pos_; }
  [[noreturn]] void Fail(const std::string& what) const;
  const std::string& context() const { return context_; }

 private:
  template <typename T>
  T Fixed(const char* what) {
    T v;
    std::memcpy(&v, Take(sizeof(T), what), sizeof(T));
    return v;
  }
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string context_;
};

// Record encoders (whole record with opcode and length).
void EncodeHeader(std::vector<uint8_t>* out, const Header& header);
void EncodeSchema(std::vector<uint8_t>* out, const Schema& schema);
void EncodeChannel(std::vector<uint8_t>* out, const Channel& channel);
void EncodeMessageIndex(std::vector<uint8_t>* out, uint16_t channel_id,
                        const std::vector<std::pair<Timestamp, uint64_t>>& entries);
void EncodeChunkIndex(std::vector<uint8_t>* out, const ChunkIndex& index);
void EncodeStatistics(std::vector<uint8_t>* out, const Statistics& stats);
void EncodeDataEnd(std::vector<uint8_t>* out, uint32_t data_crc);

// Record decoders (content only, without opcode and length).
Header DecodeHeader(Decoder& d);
Schema DecodeSchema(Decoder& d);
Channel DecodeChannel(Decoder& d);
// Equal in every field (a record repeated with the same id must repeat its content).
bool SameSchema(const Schema& a, const Schema& b);
bool SameChannel(const Channel& a, const Channel& b);
ChunkIndex DecodeChunkIndex(Decoder& d);
Statistics DecodeStatistics(Decoder& d);

struct ChunkHeader {
  Timestamp message_start_time = 0;
  Timestamp message_end_time = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  const uint8_t* records = nullptr;  // compressed records, into the decoder's buffer
  uint64_t records_size = 0;
};
ChunkHeader DecodeChunkHeader(Decoder& d);

// Compression of chunk records. Throw McapError naming `context` on failure.
void Compress(Compression compression, int zstd_level, const std::vector<uint8_t>& in,
              std::vector<uint8_t>* out);
void Decompress(const std::string& compression, const uint8_t* in, size_t in_size,
                uint64_t uncompressed_size, std::vector<uint8_t>* out, const std::string& context);

// Writes the summary (schemas, channels, statistics, chunk indexes), the summary offsets, the
// footer with the summary CRC and the trailing magic, at `summary_start` (the current end).
// Returns the bytes to append.
std::vector<uint8_t> EncodeSummaryAndFooter(const Summary& summary, const Statistics& stats,
                                            uint64_t summary_start);

// The output file (every write checked, unbuffered: callers write whole records or chunks)
// with the running data-section CRC and position. I/O errors throw McapError naming the file,
// the offset and the OS error.
class FileSink {
 public:
  void Open(const std::string& path);  // creates or truncates
  void Write(const void* data, size_t size);
  void Flush(bool sync);  // sync: fdatasync (writes are not buffered here)
  // Cuts the file to `size` bytes and sets the running CRC to `crc` (its value at `size`).
  void TruncateTo(uint64_t size, uint32_t crc);
  // OutputFile::Reserve: false when the file system cannot reserve space.
  bool Reserve(uint64_t offset, uint64_t length);
  void Close();
  bool is_open() const { return file_.is_open(); }
  uint64_t position() const { return file_.position(); }
  uint32_t crc() const { return crc_; }
  bool crc_enabled = true;

 private:
  OutputFile file_;
  uint32_t crc_ = 0;
};

}  // namespace internal
}  // namespace mcap
}  // namespace terrain
