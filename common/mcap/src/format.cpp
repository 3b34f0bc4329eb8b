#include "format.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <limits>
#include <memory>
#include <stdexcept>

#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

namespace terrain {
namespace mcap {

std::string OpcodeName(uint8_t opcode) {
  switch (static_cast<Opcode>(opcode)) {
    case Opcode::kHeader: return "Header";
    case Opcode::kFooter: return "Footer";
    case Opcode::kSchema: return "Schema";
    case Opcode::kChannel: return "Channel";
    case Opcode::kMessage: return "Message";
    case Opcode::kChunk: return "Chunk";
    case Opcode::kMessageIndex: return "Message Index";
    case Opcode::kChunkIndex: return "Chunk Index";
    case Opcode::kAttachment: return "Attachment";
    case Opcode::kAttachmentIndex: return "Attachment Index";
    case Opcode::kStatistics: return "Statistics";
    case Opcode::kMetadata: return "Metadata";
    case Opcode::kMetadataIndex: return "Metadata Index";
    case Opcode::kSummaryOffset: return "Summary Offset";
    case Opcode::kDataEnd: return "Data End";
  }
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "opcode 0x%02x", opcode);
  return buffer;
}

const char* CompressionName(Compression compression) {
  switch (compression) {
    case Compression::kNone: return "";
    case Compression::kZstd: return "zstd";
    case Compression::kLz4: return "lz4";
  }
  return "";
}

Compression ParseCompression(const std::string& name) {
  if (name.empty() || name == "none") return Compression::kNone;
  if (name == "zstd") return Compression::kZstd;
  if (name == "lz4") return Compression::kLz4;
  throw std::invalid_argument("unknown compression '" + name + "' (none, zstd or lz4)");
}

namespace internal {

uint32_t Crc32Update(uint32_t crc, const void* data, size_t size) {
  const auto* p = static_cast<const Bytef*>(data);
  // zlib takes uInt lengths: feed very large buffers in pieces.
  while (size > 0) {
    const uInt n = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = static_cast<uint32_t>(crc32(crc, p, n));
    p += n;
    size -= n;
  }
  return crc;
}

void Encoder::StringMap(const std::map<std::string, std::string>& map) {
  uint32_t bytes = 0;
  for (const auto& [k, v] : map) bytes += static_cast<uint32_t>(8 + k.size() + v.size());
  U32(bytes);
  for (const auto& [k, v] : map) {
    String(k);
    String(v);
  }
}

void Encoder::U16U64Map(const std::map<uint16_t, uint64_t>& map) {
  U32(static_cast<uint32_t>(map.size() * 10));
  for (const auto& [k, v] : map) {
    U16(k);
    U64(v);
  }
}

size_t Encoder::BeginRecord(Opcode opcode) {
  const size_t begin = out_->size();
  U8(static_cast<uint8_t>(opcode));
  U64(0);
  return begin;
}

void Encoder::EndRecord(size_t begin) {
  const uint64_t length = out_->size() - begin - 9;
  std::memcpy(out_->data() + begin + 1, &length, 8);
}

void Decoder::Fail(const std::string& what) const {
  throw McapError(context_ + ": " + what);
}

const uint8_t* Decoder::Take(size_t n, const char* field) {
  if (n > size_ - pos_) {
    Fail(std::string("record too short for its ") + field + " field (needs " + std::to_string(n) +
         " bytes at byte " + std::to_string(pos_) + " of " + std::to_string(size_) + ")");
  }
  const uint8_t* p = data_ + pos_;
  pos_ += n;
  return p;
}

std::string Decoder::String(const char* field) {
  const uint32_t n = U32();
  const uint8_t* p = Take(n, field);
  return std::string(reinterpret_cast<const char*>(p), n);
}

const uint8_t* Decoder::Bytes32(const char* field, uint32_t* size) {
  *size = U32();
  return Take(*size, field);
}

std::map<std::string, std::string> Decoder::StringMap(const char* field) {
  const uint32_t bytes = U32();
  Decoder inner(Take(bytes, field), bytes, context_ + " (" + field + ")");
  std::map<std::string, std::string> map;
  while (inner.remaining() > 0) {
    std::string key = inner.String("key");
    map[key] = inner.String("value");
  }
  return map;
}

std::map<uint16_t, uint64_t> Decoder::U16U64Map(const char* field) {
  const uint32_t bytes = U32();
  Decoder inner(Take(bytes, field), bytes, context_ + " (" + field + ")");
  std::map<uint16_t, uint64_t> map;
  while (inner.remaining() > 0) {
    const uint16_t key = inner.U16();
    map[key] = inner.U64();
  }
  return map;
}

void EncodeHeader(std::vector<uint8_t>* out, const Header& header) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kHeader);
  e.String(header.profile);
  e.String(header.library);
  e.EndRecord(r);
}

void EncodeSchema(std::vector<uint8_t>* out, const Schema& schema) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kSchema);
  e.U16(schema.id);
  e.String(schema.name);
  e.String(schema.encoding);
  e.String(schema.data);  // uint32 length + bytes, like a string
  e.EndRecord(r);
}

void EncodeChannel(std::vector<uint8_t>* out, const Channel& channel) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kChannel);
  e.U16(channel.id);
  e.U16(channel.schema_id);
  e.String(channel.topic);
  e.String(channel.message_encoding);
  e.StringMap(channel.metadata);
  e.EndRecord(r);
}

void EncodeMessageIndex(std::vector<uint8_t>* out, uint16_t channel_id,
                        const std::vector<std::pair<Timestamp, uint64_t>>& entries) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kMessageIndex);
  e.U16(channel_id);
  e.U32(static_cast<uint32_t>(entries.size() * 16));
  for (const auto& [time, offset] : entries) {
    e.U64(time);
    e.U64(offset);
  }
  e.EndRecord(r);
}

void EncodeChunkIndex(std::vector<uint8_t>* out, const ChunkIndex& index) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kChunkIndex);
  e.U64(index.message_start_time);
  e.U64(index.message_end_time);
  e.U64(index.chunk_start_offset);
  e.U64(index.chunk_length);
  e.U16U64Map(index.message_index_offsets);
  e.U64(index.message_index_length);
  e.String(index.compression);
  e.U64(index.compressed_size);
  e.U64(index.uncompressed_size);
  e.EndRecord(r);
}

void EncodeStatistics(std::vector<uint8_t>* out, const Statistics& s) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kStatistics);
  e.U64(s.message_count);
  e.U16(s.schema_count);
  e.U32(s.channel_count);
  e.U32(s.attachment_count);
  e.U32(s.metadata_count);
  e.U32(s.chunk_count);
  e.U64(s.message_start_time);
  e.U64(s.message_end_time);
  e.U16U64Map(s.channel_message_counts);
  e.EndRecord(r);
}

void EncodeDataEnd(std::vector<uint8_t>* out, uint32_t data_crc) {
  Encoder e(out);
  const size_t r = e.BeginRecord(Opcode::kDataEnd);
  e.U32(data_crc);
  e.EndRecord(r);
}

Header DecodeHeader(Decoder& d) {
  Header h;
  h.profile = d.String("profile");
  h.library = d.String("library");
  return h;
}

Schema DecodeSchema(Decoder& d) {
  Schema s;
  s.id = d.U16();
  s.name = d.String("name");
  s.encoding = d.String("encoding");
  s.data = d.String("data");
  if (s.id == 0) d.Fail("schema id 0 is reserved");
  return s;
}

bool SameSchema(const Schema& a, const Schema& b) {
  return a.id == b.id && a.name == b.name && a.encoding == b.encoding && a.data == b.data;
}

bool SameChannel(const Channel& a, const Channel& b) {
  return a.id == b.id && a.schema_id == b.schema_id && a.topic == b.topic &&
         a.message_encoding == b.message_encoding && a.metadata == b.metadata;
}

Channel DecodeChannel(Decoder& d) {
  Channel c;
  c.id = d.U16();
  c.schema_id = d.U16();
  c.topic = d.String("topic");
  c.message_encoding = d.String("message_encoding");
  c.metadata = d.StringMap("metadata");
  return c;
}

ChunkIndex DecodeChunkIndex(Decoder& d) {
  ChunkIndex i;
  i.message_start_time = d.U64();
  i.message_end_time = d.U64();
  i.chunk_start_offset = d.U64();
  i.chunk_length = d.U64();
  i.message_index_offsets = d.U16U64Map("message_index_offsets");
  i.message_index_length = d.U64();
  i.compression = d.String("compression");
  i.compressed_size = d.U64();
  i.uncompressed_size = d.U64();
  return i;
}

Statistics DecodeStatistics(Decoder& d) {
  Statistics s;
  s.message_count = d.U64();
  s.schema_count = d.U16();
  s.channel_count = d.U32();
  s.attachment_count = d.U32();
  s.metadata_count = d.U32();
  s.chunk_count = d.U32();
  s.message_start_time = d.U64();
  s.message_end_time = d.U64();
  s.channel_message_counts = d.U16U64Map("channel_message_counts");
  return s;
}

ChunkHeader DecodeChunkHeader(Decoder& d) {
  ChunkHeader c;
  c.message_start_time = d.U64();
  c.message_end_time = d.U64();
  c.uncompressed_size = d.U64();
  c.uncompressed_crc = d.U32();
  c.compression = d.String("compression");
  c.records_size = d.U64();
  c.records = d.Take(static_cast<size_t>(std::min<uint64_t>(c.records_size, SIZE_MAX)), "records");
  return c;
}

void Compress(Compression compression, int zstd_level, const std::vector<uint8_t>& in,
              std::vector<uint8_t>* out) {
  switch (compression) {
    case Compression::kNone:
      *out = in;
      return;
    case Compression::kZstd: {
      out->resize(ZSTD_compressBound(in.size()));
      const size_t n = ZSTD_compress(out->data(), out->size(), in.data(), in.size(), zstd_level);
      if (ZSTD_isError(n)) throw McapError(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
      out->resize(n);
      return;
    }
    case Compression::kLz4: {
      LZ4F_preferences_t prefs{};
      prefs.frameInfo.contentSize = in.size();
      out->resize(LZ4F_compressFrameBound(in.size(), &prefs));
      const size_t n = LZ4F_compressFrame(out->data(), out->size(), in.data(), in.size(), &prefs);
      if (LZ4F_isError(n)) throw McapError(std::string("lz4 compression failed: ") + LZ4F_getErrorName(n));
      out->resize(n);
      return;
    }
  }
}

namespace {

// The largest chunk this reader decompresses [bytes]; no writer of ours comes close (chunks are
// WriterOptions::chunk_size, a few MiB).
constexpr uint64_t kMaxUncompressedChunk = 1ull << 32;

// Output of a streaming decompressor that grows as the decompressor fills it, so the memory a
// chunk takes follows what its data really holds, never what its (possibly corrupted) header
// claims. Capacity is capped at `expected + 1` bytes: reaching the cap means the data holds
// more than the header says.
class GrowingOutput {
 public:
  GrowingOutput(std::vector<uint8_t>* out, uint64_t expected, size_t in_size)
      : out_(out), cap_(static_cast<size_t>(expected) + 1) {
    // Start at what honest data needs in most cases (the header's size, but no more than a
    // generous ratio of the input), then double.
    const size_t start = std::max<size_t>(size_t{1} << 20, in_size * 8);
    out_->resize(std::min(cap_, start));
  }
  uint8_t* free_begin() { return out_->data() + produced_; }
  size_t free_size() const { return out_->size() - produced_; }
  void Produced(size_t n) { produced_ += n; }
  size_t produced() const { return produced_; }
  bool overflowed() const { return produced_ == cap_; }
  // Makes room when the buffer is full and the cap allows it.
  void GrowIfFull() {
    if (produced_ < out_->size() || out_->size() == cap_) return;
    out_->resize(std::min(cap_, out_->size() * 2));
  }
  void Finish() { out_->resize(produced_); }

 private:
  std::vector<uint8_t>* out_;
  size_t cap_;
  size_t produced_ = 0;
};

}  // namespace

void Decompress(const std::string& compression, const uint8_t* in, size_t in_size,
                uint64_t uncompressed_size, std::vector<uint8_t>* out, const std::string& context) {
  // Everything a header field can claim is checked before memory is taken for it; decompressed
  // data goes into a buffer that grows with the output (a corrupted size field or frame header
  // must not exhaust memory).
  if (compression != "" && compression != "zstd" && compression != "lz4") {
    throw McapError(context + ": unsupported chunk compression '" + compression + "'");
  }
  uint64_t limit = kMaxUncompressedChunk;
  if (compression.empty()) limit = in_size;
  if (compression == "lz4") limit = static_cast<uint64_t>(in_size) * 256 + 64;  // LZ4's max ratio
  if (uncompressed_size > limit) {
    throw McapError(context + ": uncompressed size " + std::to_string(uncompressed_size) +
                    " is impossible for " + std::to_string(in_size) + " bytes of '" + compression +
                    "' data" + (compression.empty() || compression == "lz4" ? "" : " (at most 4 GiB per chunk)"));
  }
  if (compression.empty()) {
    if (in_size != uncompressed_size) {
      throw McapError(context + ": uncompressed chunk holds " + std::to_string(in_size) +
                      " bytes, its header says " + std::to_string(uncompressed_size));
    }
    out->assign(in, in + in_size);
    return;
  }
  GrowingOutput output(out, uncompressed_size, in_size);
  const auto size_mismatch = [&](const std::string& codec, bool complete) {
    return McapError(context + ": " + codec + " data decompressed to " +
                     (output.overflowed() ? "more than " + std::to_string(uncompressed_size)
                                          : std::to_string(output.produced())) +
                     " bytes (frame " + (complete ? "complete" : "incomplete") +
                     "), the chunk header says " + std::to_string(uncompressed_size));
  };
  if (compression == "zstd") {
    std::unique_ptr<ZSTD_DCtx, size_t (*)(ZSTD_DCtx*)> stream(ZSTD_createDCtx(), ZSTD_freeDCtx);
    if (stream == nullptr) throw McapError(context + ": cannot create a zstd decompression context");
    // zstd's streaming decoder refuses frames whose window exceeds 2^27 bytes unless told
    // otherwise; a chunk may need a window as large as itself.
    int window_log = 27;
    while (window_log < 31 && (uint64_t{1} << window_log) < uncompressed_size) ++window_log;
    ZSTD_DCtx_setParameter(stream.get(), ZSTD_d_windowLogMax, window_log);
    ZSTD_inBuffer input{in, in_size, 0};
    size_t status = 1;  // 0: at the end of a frame
    while (!output.overflowed() && (input.pos < input.size || status != 0)) {
      output.GrowIfFull();
      ZSTD_outBuffer buffer{output.free_begin(), output.free_size(), 0};
      const size_t consumed_before = input.pos;
      status = ZSTD_decompressStream(stream.get(), &buffer, &input);
      if (ZSTD_isError(status)) throw McapError(context + ": zstd decompression failed: " + ZSTD_getErrorName(status));
      output.Produced(buffer.pos);
      // No progress with room to write means the input ends inside a frame.
      if (buffer.pos == 0 && input.pos == consumed_before && buffer.size > 0) break;
    }
    if (status != 0 || output.overflowed() || output.produced() != uncompressed_size) {
      throw size_mismatch("zstd", status == 0);
    }
    output.Finish();
    return;
  }
  // lz4 frame format
  LZ4F_dctx* raw_context = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw_context, LZ4F_VERSION))) {
    throw McapError(context + ": cannot create an lz4 decompression context");
  }
  std::unique_ptr<LZ4F_dctx, LZ4F_errorCode_t (*)(LZ4F_dctx*)> lz4(raw_context, LZ4F_freeDecompressionContext);
  size_t consumed = 0;
  size_t status = 1;  // 0: frame complete
  while (status != 0 && !output.overflowed()) {
    output.GrowIfFull();
    size_t written = output.free_size();
    size_t read = in_size - consumed;
    status = LZ4F_decompress(lz4.get(), output.free_begin(), &written, in + consumed, &read, nullptr);
    if (LZ4F_isError(status)) {
      throw McapError(context + ": lz4 decompression failed: " + LZ4F_getErrorName(status));
    }
    output.Produced(written);
    consumed += read;
    if (written == 0 && read == 0) break;  // input ends inside the frame
  }
  if (status != 0 || output.overflowed() || output.produced() != uncompressed_size) {
    throw size_mismatch("lz4", status == 0);
  }
  output.Finish();
}

std::vector<uint8_t> EncodeSummaryAndFooter(const Summary& summary, const Statistics& stats,
                                            uint64_t summary_start) {
  std::vector<uint8_t> out;
  struct Group {
    Opcode opcode;
    uint64_t start;
    uint64_t length;
  };
  std::vector<Group> groups;
  auto group = [&](Opcode opcode, auto&& encode_all) {
    const size_t begin = out.size();
    encode_all();
    if (out.size() > begin) groups.push_back({opcode, summary_start + begin, out.size() - begin});
  };
  group(Opcode::kSchema, [&] {
    for (const auto& [id, s] : summary.schemas) EncodeSchema(&out, s);
  });
  group(Opcode::kChannel, [&] {
    for (const auto& [id, c] : summary.channels) EncodeChannel(&out, c);
  });
  group(Opcode::kStatistics, [&] { EncodeStatistics(&out, stats); });
  group(Opcode::kChunkIndex, [&] {
    for (const auto& i : summary.chunk_indexes) EncodeChunkIndex(&out, i);
  });
  const uint64_t summary_offset_start = summary_start + out.size();
  Encoder e(&out);
  for (const auto& g : groups) {
    const size_t r = e.BeginRecord(Opcode::kSummaryOffset);
    e.U8(static_cast<uint8_t>(g.opcode));
    e.U64(g.start);
    e.U64(g.length);
    e.EndRecord(r);
  }
  // Footer: the summary CRC covers the summary, the offsets and the footer up to its CRC field.
  e.U8(static_cast<uint8_t>(Opcode::kFooter));
  e.U64(8 + 8 + 4);
  e.U64(summary_start);
  e.U64(summary_offset_start);
  const uint32_t crc = Crc32Update(0, out.data(), out.size());
  e.U32(crc);
  e.Raw(kMagic, sizeof(kMagic));
  return out;
}

void FileSink::Open(const std::string& path) {
  try {
    file_ = OutputFile(path);
  } catch (const FileError& e) {
    throw McapError(e.what());
  }
  crc_ = 0;
}

void FileSink::Write(const void* data, size_t size) {
  if (size == 0) return;
  try {
    file_.Write(data, size);
  } catch (const FileError& e) {
    throw McapError(e.what());
  }
  if (crc_enabled) crc_ = Crc32Update(crc_, data, size);
}

void FileSink::Flush(bool sync) {
  if (!sync || !file_.is_open()) return;
  try {
    file_.Sync();
  } catch (const FileError& e) {
    throw McapError(e.what());
  }
}

void FileSink::TruncateTo(uint64_t size, uint32_t crc) {
  try {
    file_.Truncate(size);
  } catch (const FileError& e) {
    throw McapError(e.what());
  }
  crc_ = crc;
}

bool FileSink::Reserve(uint64_t offset, uint64_t length) {
  try {
    return file_.Reserve(offset, length);
  } catch (const FileError& e) {
    throw McapError(e.what());
  }
}

void FileSink::Close() {
  try {
    file_.Close();
  } catch (const FileError& e) {
    throw McapError(e.what());
  }
}

}  // namespace internal
}  // namespace mcap
}  // namespace terrain
