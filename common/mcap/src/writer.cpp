#include "terrain/mcap/writer.h"

#include <algorithm>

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
  std::vector<uint8_t> scratch;     // record headers, message indexes
  std::vector<uint8_t> compressed;  // compressed chunk records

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
    sink.Write(scratch.data(), scratch.size());
    sink.Write(records->data(), records->size());
    index.chunk_length = 9 + length;

    scratch.clear();
    const uint64_t indexes_start = sink.position();
    for (const auto& [channel, entries] : chunk_index_entries) {
      index.message_index_offsets[channel] = indexes_start + scratch.size();
      internal::EncodeMessageIndex(&scratch, channel, entries);
    }
    sink.Write(scratch.data(), scratch.size());
    index.message_index_length = scratch.size();
    summary.chunk_indexes.push_back(std::move(index));
    ++stats.chunk_count;

    chunk.clear();
    chunk_index_entries.clear();
    chunk_messages = 0;
    sink.Flush(options.sync_each_chunk);
  }
};

Writer::Writer(const std::string& path, WriterOptions options) : impl_(std::make_unique<Impl>()) {
  if (options.chunk_size == 0) throw McapError(path + ": chunk size must be positive");
  impl_->path = path;
  impl_->options = std::move(options);
  impl_->sink.Open(path, "wb");
  impl_->sink.Write(kMagic, sizeof(kMagic));
  std::vector<uint8_t> header;
  internal::EncodeHeader(&header, Header{impl_->options.profile, impl_->options.library});
  impl_->sink.Write(header.data(), header.size());
  impl_->sink.Flush(false);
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
  if (impl_->closed) throw McapError(impl_->path + ": AddSchema on a closed writer");
  if (impl_->summary.schemas.size() >= 65535) throw McapError(impl_->path + ": too many schemas");
  Schema schema{static_cast<uint16_t>(impl_->summary.schemas.size() + 1), name, encoding, data};
  std::vector<uint8_t> record;
  internal::EncodeSchema(&record, schema);
  impl_->sink.Write(record.data(), record.size());
  impl_->summary.schemas[schema.id] = schema;
  impl_->stats.schema_count = static_cast<uint16_t>(impl_->summary.schemas.size());
  return schema.id;
}

uint16_t Writer::AddChannel(uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata) {
  if (impl_->closed) throw McapError(impl_->path + ": AddChannel on a closed writer");
  if (schema_id != 0 && !impl_->summary.schemas.count(schema_id)) {
    throw McapError(impl_->path + ": channel " + topic + " refers to unknown schema " +
                    std::to_string(schema_id));
  }
  if (impl_->summary.channels.size() >= 65535) throw McapError(impl_->path + ": too many channels");
  Channel channel{static_cast<uint16_t>(impl_->summary.channels.size() + 1), schema_id, topic,
                  message_encoding, metadata};
  std::vector<uint8_t> record;
  internal::EncodeChannel(&record, channel);
  impl_->sink.Write(record.data(), record.size());
  impl_->summary.channels[channel.id] = channel;
  impl_->stats.channel_count = static_cast<uint32_t>(impl_->summary.channels.size());
  impl_->stats.channel_message_counts[channel.id];  // listed even without messages
  return channel.id;
}

void Writer::Write(const OutgoingMessage& m) {
  Impl& s = *impl_;
  if (s.closed) throw McapError(s.path + ": Write on a closed writer");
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
  if (impl_->closed) return;
  impl_->WriteChunk();
  impl_->sink.Flush(impl_->options.sync_each_chunk);
}

void Writer::Close() {
  Impl& s = *impl_;
  if (s.closed) return;
  s.closed = true;
  s.WriteChunk();
  std::vector<uint8_t> data_end;
  internal::EncodeDataEnd(&data_end, s.sink.crc());
  s.sink.Write(data_end.data(), data_end.size());
  const std::vector<uint8_t> tail = internal::EncodeSummaryAndFooter(s.summary, s.stats, s.sink.position());
  s.sink.Write(tail.data(), tail.size());
  s.sink.Flush(s.options.sync_each_chunk);
  s.sink.Close();
}

bool Writer::closed() const { return impl_->closed; }
const std::string& Writer::path() const { return impl_->path; }
uint64_t Writer::file_size() const { return impl_->sink.position(); }
uint64_t Writer::open_chunk_bytes() const { return impl_->chunk.size(); }
const Statistics& Writer::statistics() const { return impl_->stats; }
const Summary& Writer::summary() const { return impl_->summary; }

}  // namespace mcap
}  // namespace terrain
