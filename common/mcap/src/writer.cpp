#include "terrain/mcap/writer.h"

#include <algorithm>
#include <cstdio>

#include "format.h"

namespace terrain {
namespace mcap {

using internal::Encoder;

struct Writer::Impl {
  std::string path;
  WriterOptions options;
  internal::FileSink sink;
  bool closed = false;
  Summary summary;
  Statistics stats;

  // The open chunk: its records (uncompressed) and per-channel message index entries.
  std::vector<uint8_t> chunk;
  std::map<uint16_t, std::vector<std::pair<Timestamp, uint64_t>>> chunk_index_entries;
  Timestamp chunk_start = 0;
  Timestamp chunk_end = 0;
  uint64_t chunk_messages = 0;
  std::vector<uint8_t> scratch;     // record headers
  std::vector<uint8_t> indexes;     // the message indexes of a chunk
  std::vector<uint8_t> compressed;  // compressed chunk records

  // The file up to `good_end` is sound (complete records; the open chunk is not written yet):
  // its data-section CRC there and the statistics of what it holds.
  uint64_t good_end = 0;  // [bytes]
  uint32_t good_crc = 0;
  Statistics good_stats;
  std::string failure;                  // the first I/O error; the writer is failed once set
  bool cut_failed = false;              // the file could not be cut back to good_end
  // Space for the summary is kept allocated beyond the data (OutputFile::Reserve), so that
  // after a write error, cut back to good_end, the file can always be finished.
  bool reserve_supported = true;
  uint64_t summary_reserve = 4096;  // [bytes] summary records so far + statistics, offsets, footer

  // Before writing `bytes` at good_end: allocates them and the summary after them. Throws
  // McapError (the writer fails) when the disk has no such room.
  void Reserve(uint64_t bytes) {
    if (!reserve_supported) return;
    try {
      reserve_supported = sink.Reserve(good_end, bytes + summary_reserve);
    } catch (const std::exception& e) {
      throw McapError(Fail(e));
    }
  }

  void Commit() {
    good_end = sink.position();
    good_crc = sink.crc();
    good_stats = stats;
  }

  void CheckUsable(const char* what) const {
    if (closed) throw McapError(path + ": " + what + " on a closed writer");
    if (!failure.empty()) throw McapError(path + ": " + what + " after a write error (" + failure + ")");
  }

  // An I/O error: the open chunk's messages are lost, the file is cut back to its sound part,
  // and the writer accepts nothing more (Close() finishes the file). Returns the message.
  std::string Fail(const std::exception& e) {
    failure = e.what();
    chunk.clear();
    chunk_index_entries.clear();
    chunk_messages = 0;
    stats = good_stats;
    try {
      sink.TruncateTo(good_end, good_crc);
    } catch (const std::exception& t) {
      failure += "; " + std::string(t.what());
      cut_failed = true;
    }
    return failure;
  }

  void WriteChunk() {
    if (chunk_messages == 0 && chunk.empty()) return;
    const uint32_t crc = internal::Crc32Update(0, chunk.data(), chunk.size());
    const std::vector<uint8_t>* records = &chunk;
    if (options.compression != Compression::kNone) {
      internal::Compress(options.compression, options.zstd_level, chunk, &compressed);
      records = &compressed;
    }
    const std::string compression = CompressionName(options.compression);
    ChunkIndex index;
    index.message_start_time = chunk_start;
    index.message_end_time = chunk_end;
    index.chunk_start_offset = sink.position();
    index.compression = compression;
    index.compressed_size = records->size();
    index.uncompressed_size = chunk.size();

    scratch.clear();
    Encoder e(&scratch);
    e.U8(static_cast<uint8_t>(Opcode::kChunk));
    const uint64_t length = 8 + 8 + 8 + 4 + 4 + compression.size() + 8 + records->size();
    e.U64(length);
    e.U64(chunk_start);
    e.U64(chunk_end);
    e.U64(chunk.size());
    e.U32(crc);
    e.String(compression);
    e.U64(records->size());
    index.chunk_length = 9 + length;
    indexes.clear();
    const uint64_t indexes_start = index.chunk_start_offset + scratch.size() + records->size();
    for (const auto& [channel, entries] : chunk_index_entries) {
      index.message_index_offsets[channel] = indexes_start + indexes.size();
      internal::EncodeMessageIndex(&indexes, channel, entries);
    }
    index.message_index_length = indexes.size();
    std::vector<uint8_t> index_record;
    internal::EncodeChunkIndex(&index_record, index);
    summary_reserve += index_record.size();
    Reserve(scratch.size() + records->size() + indexes.size());
    try {
      sink.Write(scratch.data(), scratch.size());
      sink.Write(records->data(), records->size());
      sink.Write(indexes.data(), indexes.size());
      sink.Flush(options.sync_each_chunk);
    } catch (const std::exception& e) {
      throw McapError(Fail(e));
    }
    summary.chunk_indexes.push_back(std::move(index));
    ++stats.chunk_count;

    chunk.clear();
    chunk_index_entries.clear();
    chunk_messages = 0;
    Commit();
  }

  // Appends a record outside chunks (schema, channel) that the summary repeats; an I/O error
  // fails the writer.
  void WriteRecord(const std::vector<uint8_t>& record) {
    summary_reserve += record.size() + 10;  // the record again, a statistics entry
    Reserve(record.size());
    try {
      sink.Write(record.data(), record.size());
    } catch (const std::exception& e) {
      throw McapError(Fail(e));
    }
  }
};

Writer::Writer(const std::string& path, WriterOptions options) : impl_(std::make_unique<Impl>()) {
  if (options.chunk_size == 0) throw McapError(path + ": chunk size must be positive");
  impl_->path = path;
  impl_->options = std::move(options);
  impl_->sink.Open(path);
  std::vector<uint8_t> header(kMagic, kMagic + sizeof(kMagic));
  internal::EncodeHeader(&header, Header{impl_->options.profile, impl_->options.library});
  try {
    impl_->reserve_supported = impl_->sink.Reserve(0, header.size() + impl_->summary_reserve);
    impl_->sink.Write(header.data(), header.size());
  } catch (const McapError&) {
    impl_->closed = true;
    try {
      impl_->sink.Close();
    } catch (const McapError&) {
      // The write error below is the one to report.
    }
    std::remove(path.c_str());  // a file without its header is of no use
    throw;
  }
  impl_->Commit();
  impl_->chunk.reserve(impl_->options.chunk_size + (1 << 16));
}

Writer::~Writer() {
  if (!impl_->closed) {
    try {
      Close();
    } catch (const std::exception&) {
      // Destructors must not throw; Close() reports the error to callers that want it.
    }
  }
}

uint16_t Writer::AddSchema(const std::string& name, const std::string& encoding,
                           const std::string& data) {
  impl_->CheckUsable("AddSchema");
  if (impl_->summary.schemas.size() >= 65535) throw McapError(impl_->path + ": too many schemas");
  Schema schema{static_cast<uint16_t>(impl_->summary.schemas.size() + 1), name, encoding, data};
  std::vector<uint8_t> record;
  internal::EncodeSchema(&record, schema);
  impl_->WriteRecord(record);
  impl_->summary.schemas[schema.id] = schema;
  impl_->stats.schema_count = static_cast<uint16_t>(impl_->summary.schemas.size());
  impl_->Commit();
  return schema.id;
}

uint16_t Writer::AddChannel(uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata) {
  impl_->CheckUsable("AddChannel");
  if (schema_id != 0 && !impl_->summary.schemas.count(schema_id)) {
    throw McapError(impl_->path + ": channel " + topic + " refers to unknown schema " +
                    std::to_string(schema_id));
  }
  if (impl_->summary.channels.size() >= 65535) throw McapError(impl_->path + ": too many channels");
  Channel channel{static_cast<uint16_t>(impl_->summary.channels.size() + 1), schema_id, topic,
                  message_encoding, metadata};
  std::vector<uint8_t> record;
  internal::EncodeChannel(&record, channel);
  impl_->WriteRecord(record);
  impl_->summary.channels[channel.id] = channel;
  impl_->stats.channel_count = static_cast<uint32_t>(impl_->summary.channels.size());
  impl_->stats.channel_message_counts[channel.id];  // listed even without messages
  impl_->Commit();
  return channel.id;
}

void Writer::Write(const OutgoingMessage& m) {
  Impl& s = *impl_;
  s.CheckUsable("Write");
  if (!s.summary.channels.count(m.channel_id)) {
    throw McapError(s.path + ": message on unknown channel " + std::to_string(m.channel_id));
  }
  if (s.chunk_messages == 0) {
    s.chunk_start = m.log_time;
    s.chunk_end = m.log_time;
  } else {
    s.chunk_start = std::min(s.chunk_start, m.log_time);
    s.chunk_end = std::max(s.chunk_end, m.log_time);
  }
  s.chunk_index_entries[m.channel_id].emplace_back(m.log_time, s.chunk.size());
  Encoder e(&s.chunk);
  e.U8(static_cast<uint8_t>(Opcode::kMessage));
  e.U64(2 + 4 + 8 + 8 + m.size);
  e.U16(m.channel_id);
  e.U32(m.sequence);
  e.U64(m.log_time);
  e.U64(m.publish_time);
  e.Raw(m.data, m.size);
  ++s.chunk_messages;

  if (s.stats.message_count == 0) {
    s.stats.message_start_time = m.log_time;
    s.stats.message_end_time = m.log_time;
  } else {
    s.stats.message_start_time = std::min(s.stats.message_start_time, m.log_time);
    s.stats.message_end_time = std::max(s.stats.message_end_time, m.log_time);
  }
  ++s.stats.message_count;
  ++s.stats.channel_message_counts[m.channel_id];
  if (s.chunk.size() >= s.options.chunk_size) s.WriteChunk();
}

void Writer::Flush() {
  Impl& s = *impl_;
  if (s.closed || !s.failure.empty()) return;
  s.WriteChunk();
  try {
    s.sink.Flush(s.options.sync_each_chunk);
  } catch (const std::exception& e) {
    throw McapError(s.Fail(e));
  }
}

void Writer::Close() {
  Impl& s = *impl_;
  if (s.closed) return;
  s.closed = true;
  std::string error;  // an I/O error of this call
  if (s.failure.empty()) {
    try {
      s.WriteChunk();
    } catch (const McapError& e) {
      error = e.what();  // the file was cut after its last complete chunk: finish it there
    }
  }
  try {
    if (s.cut_failed) throw McapError(s.path + ": not cut back to its last complete chunk");
    std::vector<uint8_t> tail;
    internal::EncodeDataEnd(&tail, s.sink.crc());
    const std::vector<uint8_t> summary = internal::EncodeSummaryAndFooter(s.summary, s.stats, s.sink.position() + tail.size());
    tail.insert(tail.end(), summary.begin(), summary.end());
    s.sink.Write(tail.data(), tail.size());
    if (s.reserve_supported) {
      try {
        s.sink.TruncateTo(s.sink.position(), s.sink.crc());  // frees what is left of the reserve
      } catch (const McapError&) {
        // Only space beyond the end of a complete file stays allocated.
      }
    }
    s.sink.Flush(s.options.sync_each_chunk);
    s.sink.Close();
  } catch (const McapError& e) {
    const std::string what = s.failure.empty() ? std::string(e.what())
                                               : s.failure + "; the file could not be finished (" + e.what() + ")";
    if (s.failure.empty()) s.failure = e.what();
    try {
      s.sink.TruncateTo(s.good_end, s.good_crc);
      s.sink.Close();
    } catch (const McapError&) {
      // The file keeps what it has; `recover` finds the last complete chunk.
    }
    throw McapError(what + ": it ends after its last complete chunk (" + std::to_string(s.good_stats.message_count) +
                    " messages) without a summary; `terrain-recorder recover " + s.path + "` makes it readable");
  }
  if (!error.empty()) {
    throw McapError(error + "; the file was finished after its last complete chunk (" +
                    std::to_string(s.stats.message_count) + " messages)");
  }
}

bool Writer::closed() const { return impl_->closed; }
bool Writer::failed() const { return !impl_->failure.empty(); }
const std::string& Writer::error() const { return impl_->failure; }
const std::string& Writer::path() const { return impl_->path; }
uint64_t Writer::file_size() const { return impl_->sink.position(); }
uint64_t Writer::open_chunk_bytes() const { return impl_->chunk.size(); }
const Statistics& Writer::statistics() const { return impl_->stats; }
const Summary& Writer::summary() const { return impl_->summary; }

}  // namespace mcap
}  // namespace terrain
