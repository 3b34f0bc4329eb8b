#include "terrain/mcap/reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "scanner.h"

namespace terrain {
namespace mcap {

using internal::Decoder;
using internal::RecordContext;
using internal::RecordRef;
using internal::RecordScanner;

namespace {

constexpr uint64_t kFooterRecordSize = 9 + 20;  // opcode, length, two offsets, CRC

std::string Hex32(uint32_t v) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "0x%08x", v);
  return buffer;
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

struct Reader::Impl {
  std::string path;
  std::unique_ptr<Fd> fd;
  uint64_t size = 0;
  Header header;
  Summary summary;
  uint64_t data_start = 0;       // first byte after the Header record
  uint32_t crc_at_data_start = 0;
  uint64_t footer_offset = 0;
  uint64_t summary_start = 0;
  uint64_t summary_offset_start = 0;
  uint32_t summary_crc = 0;
  // Schemas and channels known so far (summary, then data section as it is read).
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;

  void AddSchema(const Schema& s, const std::string& context) {
    auto it = schemas.find(s.id);
    if (it != schemas.end() && !internal::SameSchema(it->second, s)) {
      throw McapError(context + ": schema id " + std::to_string(s.id) + " redefined differently");
    }
    schemas[s.id] = s;
  }
  void AddChannel(const Channel& c, const std::string& context) {
    auto it = channels.find(c.id);
    if (it != channels.end() && !internal::SameChannel(it->second, c)) {
      throw McapError(context + ": channel id " + std::to_string(c.id) + " redefined differently");
    }
    if (c.schema_id != 0 && !schemas.count(c.schema_id)) {
      throw McapError(context + ": channel " + c.topic + " refers to schema " +
                      std::to_string(c.schema_id) + ", which no Schema record defines");
    }
    channels[c.id] = c;
  }
  const Channel& ChannelOf(uint16_t id, const std::string& context) const {
    auto it = channels.find(id);
    if (it == channels.end()) {
      throw McapError(context + ": message on channel " + std::to_string(id) +
                      ", which no Channel record defines");
    }
    return it->second;
  }

  void ReadFooterAndSummary() {
    const std::string recover_hint =
        " (the file was cut short or damaged; `terrain-recorder recover " + path +
        "` rebuilds its index)";
    if (size < data_start + kFooterRecordSize + sizeof(kMagic)) {
      throw McapError(path + ": truncated: no Footer record" + recover_hint);
    }
    uint8_t magic[8];
    internal::ReadExactly(fd->get(), path, size - 8, magic, 8, "trailing magic");
    if (std::memcmp(magic, kMagic, 8) != 0) {
      throw McapError(path + ": truncated: the file does not end with the MCAP magic" + recover_hint);
    }
    footer_offset = size - 8 - kFooterRecordSize;
    uint8_t footer[kFooterRecordSize];
    internal::ReadExactly(fd->get(), path, footer_offset, footer, sizeof(footer), "Footer record");
    uint64_t length;
    std::memcpy(&length, footer + 1, 8);
    if (footer[0] != static_cast<uint8_t>(Opcode::kFooter) || length != 20) {
      throw McapError(path + ": no Footer record at offset " + std::to_string(footer_offset) +
                      " before the trailing magic" + recover_hint);
    }
    std::memcpy(&summary_start, footer + 9, 8);
    std::memcpy(&summary_offset_start, footer + 17, 8);
    std::memcpy(&summary_crc, footer + 25, 4);
    const std::string footer_context = RecordContext(path, footer[0], footer_offset);
    if (summary_start == 0) return;
    if (summary_start < data_start || summary_start > footer_offset) {
      throw McapError(footer_context + ": summary_start " + std::to_string(summary_start) +
                      " is outside the file's summary area");
    }
    if (summary_offset_start != 0 &&
        (summary_offset_start < summary_start || summary_offset_start > footer_offset)) {
      throw McapError(footer_context + ": summary_offset_start " + std::to_string(summary_offset_start) +
                      " is outside the summary");
    }
    // Summary, summary offsets and the footer up to its CRC field.
    std::vector<uint8_t> bytes(static_cast<size_t>(footer_offset + 9 + 16 - summary_start));
    internal::ReadExactly(fd->get(), path, summary_start, bytes.data(), bytes.size(), "summary section");
    if (summary_crc != 0) {
      const uint32_t crc = internal::Crc32Update(0, bytes.data(), bytes.size());
      if (crc != summary_crc) {
        throw McapError(footer_context + ": summary CRC mismatch (stored " + Hex32(summary_crc) +
                        ", computed " + Hex32(crc) + ")");
      }
    }
    const uint64_t end = (summary_offset_start != 0 ? summary_offset_start : footer_offset) - summary_start;
    uint64_t pos = 0;
    while (pos < end) {
      if (end - pos < 9) throw McapError(path + ": summary record at offset " + std::to_string(summary_start + pos) + " is cut short");
      const uint8_t opcode = bytes[pos];
      uint64_t len;
      std::memcpy(&len, bytes.data() + pos + 1, 8);
      const std::string context = RecordContext(path, opcode, summary_start + pos);
      if (len > end - pos - 9) throw McapError(context + ": length " + std::to_string(len) + " runs past the summary");
      Decoder d(bytes.data() + pos + 9, static_cast<size_t>(len), context);
      switch (static_cast<Opcode>(opcode)) {
        case Opcode::kSchema: {
          Schema s = internal::DecodeSchema(d);
          summary.schemas[s.id] = s;
          AddSchema(s, context);
          break;
        }
        case Opcode::kChannel: {
          Channel c = internal::DecodeChannel(d);
          summary.channels[c.id] = c;
          AddChannel(c, context);
          break;
        }
        case Opcode::kChunkIndex: {
          ChunkIndex i = internal::DecodeChunkIndex(d);
          if (i.chunk_start_offset < data_start || i.chunk_length < 9 ||
              i.chunk_start_offset + i.chunk_length > summary_start) {
            d.Fail("chunk at offset " + std::to_string(i.chunk_start_offset) + " with length " +
                   std::to_string(i.chunk_length) + " lies outside the data section");
          }
          summary.chunk_indexes.push_back(std::move(i));
          break;
        }
        case Opcode::kStatistics:
          summary.statistics = internal::DecodeStatistics(d);
          break;
        default:
          break;  // attachment / metadata indexes, unknown records: not used here
      }
      pos += 9 + len;
    }
    std::sort(summary.chunk_indexes.begin(), summary.chunk_indexes.end(),
              [](const ChunkIndex& a, const ChunkIndex& b) { return a.chunk_start_offset < b.chunk_start_offset; });
  }

  // Delivers the messages of one decoded chunk. Returns false when the callback stopped.
  bool DeliverChunk(const RecordRef& record, internal::DecodedChunk& chunk,
                    const MessageCallback& on_message, const ReadOptions& options, uint64_t* count) {
    const std::string context = RecordContext(path, record.opcode, record.offset);
    internal::DecodeChunk(path, record, &chunk);
    bool go_on = true;
    internal::ForEachChunkRecord(context, chunk.records, [&](uint8_t opcode, uint64_t offset, const uint8_t* content, uint64_t length) {
      if (!go_on) return;
      const std::string inner = context + ", " + OpcodeName(opcode) + " at byte " + std::to_string(offset) + " of its data";
      Decoder d(content, static_cast<size_t>(length), inner);
      if (opcode == static_cast<uint8_t>(Opcode::kSchema)) {
        AddSchema(internal::DecodeSchema(d), inner);
      } else if (opcode == static_cast<uint8_t>(Opcode::kChannel)) {
        AddChannel(internal::DecodeChannel(d), inner);
      } else if (opcode == static_cast<uint8_t>(Opcode::kMessage)) {
        const internal::MessageHeader m = internal::DecodeMessage(inner, content, length);
        const Channel& channel = ChannelOf(m.channel_id, inner);
        if (m.log_time < options.start_time || m.log_time > options.end_time) return;
        if (!options.topics.empty() && !options.topics.count(channel.topic)) return;
        MessageView view{m.channel_id, m.sequence, m.log_time, m.publish_time, m.data, m.size, record.offset};
        ++*count;
        go_on = on_message(channel, view);
      }
    });
    return go_on;
  }
};

Reader::Reader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.path = path;
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw McapError(path + ": cannot open: " + std::strerror(errno));
  s.fd = std::make_unique<Fd>(fd);
  struct stat st;
  if (fstat(fd, &st) != 0) throw McapError(path + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw McapError(path + ": not a regular file");
  s.size = static_cast<uint64_t>(st.st_size);
  if (s.size < 8) {
    throw McapError(path + ": not an MCAP file (" + std::to_string(s.size) +
                    " bytes, too short for the 8-byte magic)");
  }
  uint8_t magic[8];
  internal::ReadExactly(fd, path, 0, magic, 8, "leading magic");
  if (std::memcmp(magic, kMagic, 8) != 0) {
    throw McapError(path + ": not an MCAP file (the first 8 bytes are not the MCAP magic 89 4d 43 41 50 30 0d 0a)");
  }
  RecordScanner scanner(fd, path, s.size, 8, internal::Crc32Update(0, kMagic, 8));
  RecordRef record;
  if (!scanner.Next(&record)) throw McapError(path + ": truncated: no Header record after the magic");
  if (record.opcode != static_cast<uint8_t>(Opcode::kHeader)) {
    throw McapError(RecordContext(path, record.opcode, record.offset) + ": the first record must be a Header");
  }
  Decoder d(record.content, static_cast<size_t>(record.length), RecordContext(path, record.opcode, record.offset));
  s.header = internal::DecodeHeader(d);
  s.data_start = scanner.position();
  s.crc_at_data_start = scanner.crc();
  s.ReadFooterAndSummary();
}

Reader::~Reader() = default;

const std::string& Reader::path() const { return impl_->path; }
uint64_t Reader::file_size() const { return impl_->size; }
const Header& Reader::header() const { return impl_->header; }
const Summary& Reader::summary() const { return impl_->summary; }

Statistics Reader::ComputeStatistics() {
  if (impl_->summary.statistics) return *impl_->summary.statistics;
  Statistics stats;
  ReadMessages([&](const Channel& c, const MessageView& m) {
    if (stats.message_count == 0 || m.log_time < stats.message_start_time) stats.message_start_time = m.log_time;
    stats.message_end_time = std::max(stats.message_end_time, m.log_time);
    ++stats.message_count;
    ++stats.channel_message_counts[c.id];
    return true;
  });
  stats.schema_count = static_cast<uint16_t>(impl_->schemas.size());
  stats.channel_count = static_cast<uint32_t>(impl_->channels.size());
  return stats;
}

uint64_t Reader::ReadMessages(const MessageCallback& on_message, const ReadOptions& options) {
  Impl& s = *impl_;
  uint64_t count = 0;
  internal::DecodedChunk chunk;
  RecordRef record;
  if (options.start_time > 0 && !s.summary.chunk_indexes.empty()) {
    // Seek with the chunk indexes; chunks ending before start_time are skipped.
    for (const ChunkIndex& index : s.summary.chunk_indexes) {
      if (index.message_end_time < options.start_time || index.message_start_time > options.end_time) continue;
      RecordScanner scanner(s.fd->get(), s.path, s.summary_start, index.chunk_start_offset, 0);
      if (!scanner.Next(&record) || record.opcode != static_cast<uint8_t>(Opcode::kChunk) ||
          record.end() != index.chunk_start_offset + index.chunk_length) {
        throw McapError(s.path + ": the Chunk Index points at offset " + std::to_string(index.chunk_start_offset) +
                        ", where no chunk of length " + std::to_string(index.chunk_length) + " starts");
      }
      if (!s.DeliverChunk(record, chunk, on_message, options, &count)) break;
    }
    return count;
  }
  const uint64_t end = s.summary_start != 0 ? s.summary_start : s.footer_offset;
  RecordScanner scanner(s.fd->get(), s.path, end, s.data_start, s.crc_at_data_start);
  while (true) {
    const uint32_t crc_before = scanner.crc();
    if (!scanner.Next(&record)) break;
    const std::string context = RecordContext(s.path, record.opcode, record.offset);
    Decoder d(record.content, static_cast<size_t>(record.length), context);
    switch (static_cast<Opcode>(record.opcode)) {
      case Opcode::kSchema:
        s.AddSchema(internal::DecodeSchema(d), context);
        break;
      case Opcode::kChannel:
        s.AddChannel(internal::DecodeChannel(d), context);
        break;
      case Opcode::kMessage: {
        const internal::MessageHeader m = internal::DecodeMessage(context, record.content, record.length);
        const Channel& channel = s.ChannelOf(m.channel_id, context);
        if (m.log_time < options.start_time || m.log_time > options.end_time) break;
        if (!options.topics.empty() && !options.topics.count(channel.topic)) break;
        ++count;
        if (!on_message(channel, MessageView{m.channel_id, m.sequence, m.log_time, m.publish_time, m.data, m.size, 0})) return count;
        break;
      }
      case Opcode::kChunk:
        if (!s.DeliverChunk(record, chunk, on_message, options, &count)) return count;
        break;
      case Opcode::kDataEnd: {
        const uint32_t stored = d.U32();
        if (options.check_data_crc && stored != 0 && stored != crc_before) {
          throw McapError(context + ": data-section CRC mismatch (stored " + Hex32(stored) +
                          ", computed " + Hex32(crc_before) + ")");
        }
        return count;
      }
      default:
        break;
    }
  }
  return count;
}

namespace {

// The data section as Validate() reads it, on its own (the summary is compared with it at the
// end, after the data-section CRC).
struct DataSection {
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::vector<ChunkIndex> chunks;
  Statistics stats;
};

// Checks the data-section records one by one: ids defined before use and never redefined,
// chunks against their Message Index records, the Data End CRC. Throws McapError on the first
// fault; counts what it checked in the report.
class DataSectionCheck {
 public:
  DataSectionCheck(const std::string& path, ValidationReport* report)
      : path_(path), report_(*report) {}

  // Reads records up to and including the Data End record.
  void Run(RecordScanner* scanner) {
    RecordRef record;
    while (!data_end_) {
      const uint32_t crc_before = scanner->crc();
      if (!scanner->Next(&record)) break;
      ++report_.records;
      const std::string context = RecordContext(path_, record.opcode, record.offset);
      Decoder d(record.content, static_cast<size_t>(record.length), context);
      const auto opcode = static_cast<Opcode>(record.opcode);
      if (opcode != Opcode::kMessageIndex) after_chunk_ = false;
      switch (opcode) {
        case Opcode::kSchema: {
          AddSchema(internal::DecodeSchema(d), context);
          break;
        }
        case Opcode::kChannel: {
          AddChannel(internal::DecodeChannel(d), context);
          break;
        }
        case Opcode::kMessage: {
          const internal::MessageHeader m = internal::DecodeMessage(context, record.content, record.length);
          CheckChannel(m.channel_id, context);
          CountMessage(m.channel_id, m.log_time);
          break;
        }
        case Opcode::kChunk:
          ReadChunk(record, context);
          break;
        case Opcode::kMessageIndex:
          ReadMessageIndex(record, context);
          break;
        case Opcode::kDataEnd:
          ReadDataEnd(&d, crc_before, context);
          break;
        default:
          break;
      }
    }
    if (!data_end_) {
      throw McapError(path_ + ": no Data End record at the end of the data section (offset " +
                      std::to_string(scanner->position()) + ")");
    }
  }

  const DataSection& data() const { return data_; }

 private:
  void AddSchema(const Schema& schema, const std::string& context) {
    auto it = data_.schemas.find(schema.id);
    if (it != data_.schemas.end() && !internal::SameSchema(it->second, schema)) {
      throw McapError(context + ": schema id " + std::to_string(schema.id) + " redefined differently");
    }
    data_.schemas[schema.id] = schema;
  }
  void AddChannel(const Channel& channel, const std::string& context) {
    auto it = data_.channels.find(channel.id);
    if (it != data_.channels.end() && !internal::SameChannel(it->second, channel)) {
      throw McapError(context + ": channel id " + std::to_string(channel.id) + " redefined differently");
    }
    if (channel.schema_id != 0 && !data_.schemas.count(channel.schema_id)) {
      throw McapError(context + ": channel " + channel.topic + " refers to schema " +
                      std::to_string(channel.schema_id) + ", which no earlier Schema record defines");
    }
    data_.channels[channel.id] = channel;
  }
  void CheckChannel(uint16_t id, const std::string& context) const {
    if (!data_.channels.count(id)) {
      throw McapError(context + ": message on channel " + std::to_string(id) +
                      ", which no earlier Channel record defines");
    }
  }
  void CountMessage(uint16_t channel, Timestamp t) {
    Statistics& stats = data_.stats;
    if (stats.message_count == 0 || t < stats.message_start_time) stats.message_start_time = t;
    stats.message_end_time = std::max(stats.message_end_time, t);
    ++stats.message_count;
    ++stats.channel_message_counts[channel];
    ++report_.messages;
  }

  // Checks a Chunk record's contents and its header's message times; the Message Index
  // records that follow are checked against the entries it leaves.
  void ReadChunk(const RecordRef& record, const std::string& context) {
    internal::DecodeChunk(path_, record, &chunk_);
    entries_.clear();
    ChunkIndex index;
    index.message_start_time = chunk_.header.message_start_time;
    index.message_end_time = chunk_.header.message_end_time;
    index.chunk_start_offset = record.offset;
    index.chunk_length = 9 + record.length;
    index.compression = chunk_.header.compression;
    index.compressed_size = chunk_.header.records_size;
    index.uncompressed_size = chunk_.header.uncompressed_size;
    Timestamp first = UINT64_MAX, last = 0;
    internal::ForEachChunkRecord(
        context, chunk_.records,
        [&](uint8_t op, uint64_t offset, const uint8_t* content, uint64_t length) {
          ++report_.records;
          const std::string inner = context + ", " + OpcodeName(op) + " at byte " +
                                    std::to_string(offset) + " of its data";
          Decoder id(content, static_cast<size_t>(length), inner);
          if (op == static_cast<uint8_t>(Opcode::kSchema)) {
            AddSchema(internal::DecodeSchema(id), inner);
          } else if (op == static_cast<uint8_t>(Opcode::kChannel)) {
            AddChannel(internal::DecodeChannel(id), inner);
          } else if (op == static_cast<uint8_t>(Opcode::kMessage)) {
            const internal::MessageHeader m = internal::DecodeMessage(inner, content, length);
            CheckChannel(m.channel_id, inner);
            entries_[m.channel_id].emplace_back(m.log_time, offset);
            first = std::min(first, m.log_time);
            last = std::max(last, m.log_time);
            CountMessage(m.channel_id, m.log_time);
          }
        });
    if (!entries_.empty() &&
        (first != index.message_start_time || last != index.message_end_time)) {
      throw McapError(context + ": message times span " + std::to_string(first) + ".." + std::to_string(last) +
                      " [ns], the chunk header says " + std::to_string(index.message_start_time) + ".." +
                      std::to_string(index.message_end_time));
    }
    data_.chunks.push_back(std::move(index));
    ++report_.chunks;
    after_chunk_ = true;
  }

  // A Message Index record must follow its chunk and list exactly the chunk's messages on it.
  void ReadMessageIndex(const RecordRef& record, const std::string& context) {
    if (!after_chunk_)
      throw McapError(context + ": does not follow a Chunk or its other Message Index records");
    uint16_t channel = 0;
    std::vector<std::pair<Timestamp, uint64_t>> got;
    internal::DecodeMessageIndex(context, record.content, record.length, &channel, &got);
    auto expected = entries_[channel];
    std::sort(got.begin(), got.end());
    std::sort(expected.begin(), expected.end());
    std::vector<ChunkIndex>& chunks = data_.chunks;
    if (got != expected) {
      throw McapError(context + ": entries for channel " + std::to_string(channel) +
                      " do not match the messages of the chunk at offset " +
                      std::to_string(chunks.back().chunk_start_offset) + " (" + std::to_string(got.size()) +
                      " entries, the chunk has " + std::to_string(expected.size()) + " messages on it)");
    }
    chunks.back().message_index_offsets[channel] = record.offset;
    chunks.back().message_index_length += 9 + record.length;
    ++report_.message_indexes;
  }

  // `crc_before`: the data-section CRC of the bytes before the Data End record.
  void ReadDataEnd(Decoder* d, uint32_t crc_before, const std::string& context) {
    const uint32_t stored = d->U32();
    if (stored != 0 && stored != crc_before) {
      throw McapError(context + ": data-section CRC mismatch (stored " + Hex32(stored) +
                      ", computed " + Hex32(crc_before) + ")");
    }
    report_.data_crc_checked = stored != 0;
    data_end_ = true;
  }

  const std::string& path_;
  ValidationReport& report_;
  DataSection data_;
  // Message index entries of the chunk just read; Message Index records must follow it.
  std::map<uint16_t, std::vector<std::pair<Timestamp, uint64_t>>> entries_;
  bool after_chunk_ = false;
  bool data_end_ = false;
  internal::DecodedChunk chunk_;  // decoding buffer, reused from chunk to chunk
};

// The summary's Chunk Index records must be those of the data section's chunks, in order.
void CheckSummaryChunkIndexes(const std::string& path, const Summary& sum,
                              const std::vector<ChunkIndex>& chunks) {
  if (sum.chunk_indexes.size() != chunks.size()) {
    throw McapError(path + ": the summary lists " + std::to_string(sum.chunk_indexes.size()) +
                    " Chunk Index records, the data section has " + std::to_string(chunks.size()) + " chunks");
  }
  for (size_t i = 0; i < chunks.size(); ++i) {
    const ChunkIndex& a = sum.chunk_indexes[i];
    const ChunkIndex& b = chunks[i];
    const std::string what = path + ": summary Chunk Index of the chunk at offset " +
                             std::to_string(b.chunk_start_offset);
    if (a.chunk_start_offset != b.chunk_start_offset || a.chunk_length != b.chunk_length) throw McapError(what + ": wrong offset or length");
    if (a.message_start_time != b.message_start_time || a.message_end_time != b.message_end_time) throw McapError(what + ": wrong message times");
    if (a.compression != b.compression || a.compressed_size != b.compressed_size || a.uncompressed_size != b.uncompressed_size) throw McapError(what + ": wrong compression or sizes");
    if (a.message_index_offsets != b.message_index_offsets || a.message_index_length != b.message_index_length) throw McapError(what + ": wrong Message Index offsets");
  }
}

// The summary's Statistics record must count what the data section holds.
void CheckSummaryStatistics(const std::string& path, const Statistics& st,
                            const DataSection& data) {
  const Statistics& stats = data.stats;
  const std::string what = path + ": summary Statistics: ";
  if (st.message_count != stats.message_count) throw McapError(what + "message_count " + std::to_string(st.message_count) + ", the data section has " + std::to_string(stats.message_count));
  if (st.chunk_count != data.chunks.size())
    throw McapError(what + "chunk_count " + std::to_string(st.chunk_count) +
                    ", the data section has " + std::to_string(data.chunks.size()));
  if (stats.message_count > 0 && (st.message_start_time != stats.message_start_time || st.message_end_time != stats.message_end_time)) throw McapError(what + "wrong message start/end time");
  for (const auto& [channel, n] : st.channel_message_counts) {
    const auto it = stats.channel_message_counts.find(channel);
    if ((it == stats.channel_message_counts.end() ? 0 : it->second) != n) throw McapError(what + "wrong message count of channel " + std::to_string(channel));
  }
  if (st.schema_count != data.schemas.size() || st.channel_count != data.channels.size())
    throw McapError(what + "wrong schema or channel count");
}

// The summary must describe the data section exactly.
void CheckSummary(const std::string& path, const Summary& sum, const DataSection& data) {
  CheckSummaryChunkIndexes(path, sum, data.chunks);
  if (sum.statistics) CheckSummaryStatistics(path, *sum.statistics, data);
  for (const auto& [id, schema] : sum.schemas) {
    auto it = data.schemas.find(id);
    if (it == data.schemas.end() || !internal::SameSchema(it->second, schema))
      throw McapError(path + ": summary Schema " + std::to_string(id) +
                      " is not in the data section");
  }
  for (const auto& [id, channel] : sum.channels) {
    auto it = data.channels.find(id);
    if (it == data.channels.end() || !internal::SameChannel(it->second, channel))
      throw McapError(path + ": summary Channel " + std::to_string(id) +
                      " is not in the data section");
  }
}

}  // namespace

ValidationReport Reader::Validate() {
  Impl& s = *impl_;
  ValidationReport report;
  report.summary_crc_checked = s.summary_start != 0 && s.summary_crc != 0;
  const uint64_t end = s.summary_start != 0 ? s.summary_start : s.footer_offset;
  RecordScanner scanner(s.fd->get(), s.path, end, s.data_start, s.crc_at_data_start);
  DataSectionCheck data_section(s.path, &report);
  data_section.Run(&scanner);
  if (s.summary_start == 0) return report;
  CheckSummary(s.path, s.summary, data_section.data());
  return report;
}

}  // namespace mcap
}  // namespace terrain
