// Recover(): in-place repair of a file cut short. See reader.h.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "scanner.h"
#include "terrain/mcap/reader.h"

namespace terrain {
namespace mcap {

using internal::RecordContext;
using internal::RecordRef;

namespace {

using Entries = std::map<uint16_t, std::vector<std::pair<Timestamp, uint64_t>>>;

struct PendingChunk {
  ChunkIndex index;
  Entries entries;          // expected Message Index content
  std::set<uint16_t> indexed;  // channels whose Message Index record was read and matched
  uint64_t end = 0;         // file offset after the Chunk record
  uint32_t crc_at_end = 0;  // data-section CRC of the bytes before `end`
  bool complete() const { return indexed.size() == entries.size(); }
};

// What the scan of the data section keeps: the records up to good_end, and the last chunk
// while its Message Index records are read.
struct ScanState {
  Summary summary;
  Statistics stats;
  std::optional<PendingChunk> pending;
  uint64_t good_end = 0;          // file offset after the last record kept
  uint32_t good_crc = 0;          // data-section CRC of the bytes before good_end
  bool stop_for_rebuild = false;  // the pending chunk's Message Index records are damaged
  internal::DecodedChunk chunk;   // decoding buffer, reused from chunk to chunk
};

void PwriteAll(int fd, const std::string& path, uint64_t offset, const std::vector<uint8_t>& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = pwrite(fd, bytes.data() + done, bytes.size() - done, static_cast<off_t>(offset + done));
    if (n < 0) {
      if (errno == EINTR) continue;
      throw McapError(path + ": write failed at offset " + std::to_string(offset + done) + ": " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
}

// Fills `report` and returns true when the file is already complete and valid.
bool IsCompleteAndValid(const std::string& path, RecoveryReport* report) {
  try {
    Reader reader(path);
    reader.Validate();
    report->was_complete = true;
    report->original_size = report->recovered_size = reader.file_size();
    report->chunks = reader.summary().chunk_indexes.size();
    report->messages = reader.ComputeStatistics().message_count;
    report->stop_reason = "the file is complete and valid";
    return true;
  } catch (const McapError& e) {
    report->stop_reason = e.what();  // replaced by the scan's own reason
    return false;
  }
}

// Checks the leading magic and the Header record that follows it (the scanner then stands after
// the Header); throws McapError ending in "nothing to recover" otherwise.
void CheckMagicAndHeader(int fd, const std::string& path, uint64_t size,
                         internal::RecordScanner* scanner) {
  uint8_t magic[8];
  if (size < 8) throw McapError(path + ": not an MCAP file (" + std::to_string(size) + " bytes), nothing to recover");
  internal::ReadExactly(fd, path, 0, magic, 8, "leading magic");
  if (std::memcmp(magic, kMagic, 8) != 0) {
    throw McapError(path + ": not an MCAP file (bad leading magic), nothing to recover");
  }
  RecordRef record;
  if (!scanner->Next(&record) || record.opcode != static_cast<uint8_t>(Opcode::kHeader)) {
    throw McapError(path + ": no complete Header record after the magic, nothing to recover");
  }
  // The Reader decodes the Header; a malformed one made Recover "succeed" on a file that
  // still could not be opened (found by mcap_fuzzer).
  internal::Decoder d(record.content, static_cast<size_t>(record.length),
                      RecordContext(path, record.opcode, record.offset));
  try {
    (void)internal::DecodeHeader(d);
  } catch (const McapError& e) {
    throw McapError(std::string(e.what()) + "; nothing to recover");
  }
}

void AddMessages(const Entries& entries, Statistics* stats) {
  for (const auto& [channel, list] : entries) {
    for (const auto& [t, offset] : list) {
      if (stats->message_count == 0 || t < stats->message_start_time) stats->message_start_time = t;
      stats->message_end_time = std::max(stats->message_end_time, t);
      ++stats->message_count;
      ++stats->channel_message_counts[channel];
    }
  }
}

// The pending chunk is kept; its Message Index records must all have been read.
bool ClosePending(ScanState* state) {
  if (!state->pending) return true;
  if (!state->pending->complete()) return false;
  AddMessages(state->pending->entries, &state->stats);
  state->summary.chunk_indexes.push_back(state->pending->index);
  state->pending.reset();
  return true;
}

// What the Reader insists on (reader.cpp): a schema or channel id is never redefined
// differently, a channel's schema and a message's channel are defined before. A record that
// breaks this is damage: recovery stops before it (a recovered file that does not read back
// was a fuzz finding).
void AddSchema(std::map<uint16_t, Schema>& known, const Schema& schema,
               const std::string& context) {
  auto it = known.find(schema.id);
  if (it != known.end() && !internal::SameSchema(it->second, schema)) {
    throw McapError(context + ": schema id " + std::to_string(schema.id) + " redefined differently");
  }
  known[schema.id] = schema;
}

void AddChannel(const std::map<uint16_t, Schema>& schemas, std::map<uint16_t, Channel>& known,
                const Channel& channel, const std::string& context) {
  auto it = known.find(channel.id);
  if (it != known.end() && !internal::SameChannel(it->second, channel)) {
    throw McapError(context + ": channel id " + std::to_string(channel.id) + " redefined differently");
  }
  if (channel.schema_id != 0 && !schemas.count(channel.schema_id)) {
    throw McapError(context + ": channel " + channel.topic + " refers to an undefined schema");
  }
  known[channel.id] = channel;
}

void CheckMessage(const std::map<uint16_t, Channel>& channels, uint16_t channel,
                  const std::string& context) {
  if (!channels.count(channel)) {
    throw McapError(context + ": message on channel " + std::to_string(channel) +
                    ", which no Channel record defines");
  }
}

// Decodes a Chunk record and makes it the pending chunk (its schemas and channels go into the
// summary at once); throws McapError, with nothing changed, when any of it is unsound.
void ReadChunk(const std::string& path, const RecordRef& record, const std::string& context,
               uint32_t crc_after, ScanState* state) {
  internal::DecodeChunk(path, record, &state->chunk);
  const internal::DecodedChunk& chunk = state->chunk;
  PendingChunk p;
  p.index.message_start_time = chunk.header.message_start_time;
  p.index.message_end_time = chunk.header.message_end_time;
  p.index.chunk_start_offset = record.offset;
  p.index.chunk_length = 9 + record.length;
  p.index.compression = chunk.header.compression;
  p.index.compressed_size = chunk.header.records_size;
  p.index.uncompressed_size = chunk.header.uncompressed_size;
  // The chunk's records on top of what is known; kept only when all of it is sound.
  std::map<uint16_t, Schema> schemas = state->summary.schemas;
  std::map<uint16_t, Channel> channels = state->summary.channels;
  Timestamp first = UINT64_MAX, last = 0;  // [ns] message log times of the chunk
  internal::ForEachChunkRecord(context, chunk.records, [&](uint8_t op, uint64_t at, const uint8_t* content, uint64_t length) {
    internal::Decoder d(content, static_cast<size_t>(length), context);
    if (op == static_cast<uint8_t>(Opcode::kSchema)) {
      AddSchema(schemas, internal::DecodeSchema(d), context);
    } else if (op == static_cast<uint8_t>(Opcode::kChannel)) {
      AddChannel(schemas, channels, internal::DecodeChannel(d), context);
    } else if (op == static_cast<uint8_t>(Opcode::kMessage)) {
      const internal::MessageHeader m = internal::DecodeMessage(context, content, length);
      CheckMessage(channels, m.channel_id, context);
      p.entries[m.channel_id].emplace_back(m.log_time, at);
      first = std::min(first, m.log_time);
      last = std::max(last, m.log_time);
    }
  });
  if (!p.entries.empty() && (first != p.index.message_start_time || last != p.index.message_end_time)) {
    throw McapError(context + ": message times span " + std::to_string(first) + ".." +
                    std::to_string(last) + " [ns], the chunk header says " +
                    std::to_string(p.index.message_start_time) + ".." +
                    std::to_string(p.index.message_end_time));
  }
  for (auto& [id, s] : schemas) state->summary.schemas[id] = s;
  for (auto& [id, c] : channels) state->summary.channels[id] = c;
  p.end = record.end();
  p.crc_at_end = crc_after;
  state->pending = std::move(p);
}

// Takes one data-section record into `state`. Returns false, with the reason in `stop_reason`,
// when the scan stops before it; throws McapError when the record is damaged.
bool ScanRecord(const std::string& path, const RecordRef& record, const std::string& context,
                uint32_t crc_after, ScanState* state, std::string* stop_reason) {
  const auto opcode = static_cast<Opcode>(record.opcode);
  std::optional<PendingChunk>& pending = state->pending;
  if (opcode == Opcode::kMessageIndex) {
    uint16_t channel = 0;
    std::vector<std::pair<Timestamp, uint64_t>> got;
    internal::DecodeMessageIndex(context, record.content, record.length, &channel, &got);
    if (!pending || !pending->entries.count(channel) || pending->entries.at(channel) != got ||
        pending->indexed.count(channel)) {
      *stop_reason = context + ": does not match the preceding chunk";
      state->stop_for_rebuild = pending.has_value();
      return false;
    }
    pending->indexed.insert(channel);
    pending->index.message_index_offsets[channel] = record.offset;
    pending->index.message_index_length += 9 + record.length;
    return true;
  }
  if (!ClosePending(state)) {
    *stop_reason = context + ": the preceding chunk's Message Index records are incomplete";
    state->stop_for_rebuild = true;
    return false;
  }
  if (opcode == Opcode::kDataEnd || opcode == Opcode::kFooter) {
    *stop_reason = context + ": end of the data section";
    return false;
  }
  if (opcode == Opcode::kSchema) {
    internal::Decoder d(record.content, static_cast<size_t>(record.length), context);
    AddSchema(state->summary.schemas, internal::DecodeSchema(d), context);
  } else if (opcode == Opcode::kChannel) {
    internal::Decoder d(record.content, static_cast<size_t>(record.length), context);
    AddChannel(state->summary.schemas, state->summary.channels, internal::DecodeChannel(d),
               context);
  } else if (opcode == Opcode::kMessage) {
    const internal::MessageHeader m = internal::DecodeMessage(context, record.content, record.length);
    CheckMessage(state->summary.channels, m.channel_id, context);
    AddMessages(Entries{{m.channel_id, {{m.log_time, 0}}}}, &state->stats);
  } else if (opcode == Opcode::kChunk) {
    ReadChunk(path, record, context, crc_after, state);
  }
  return true;
}

// Reads the data section from the scanner's position up to its end or the first damage;
// `report->stop_reason` says which.
void ScanDataSection(const std::string& path, internal::RecordScanner* scanner, ScanState* state,
                     RecoveryReport* report) {
  state->good_end = scanner->position();
  state->good_crc = scanner->crc();
  RecordRef record;
  report->stop_reason = "end of file";
  while (true) {
    try {
      if (!scanner->Next(&record)) break;
    } catch (const McapError& e) {
      report->stop_reason = e.what();
      break;
    }
    const std::string context = RecordContext(path, record.opcode, record.offset);
    try {
      if (!ScanRecord(path, record, context, scanner->crc(), state, &report->stop_reason)) break;
    } catch (const McapError& e) {
      report->stop_reason = e.what();
      break;
    }
    state->good_end = scanner->position();
    state->good_crc = scanner->crc();
  }
}

// The bytes that replace the file from `*cut` on: the rebuilt Message Index records of the last
// intact chunk if needed, Data End, summary and footer.
std::vector<uint8_t> BuildTail(ScanState* state, RecoveryReport* report, uint64_t* cut) {
  std::optional<PendingChunk>& pending = state->pending;
  std::vector<uint8_t> tail;
  *cut = state->good_end;
  uint32_t crc = state->good_crc;
  if (pending) {
    if (pending->complete() && !state->stop_for_rebuild) {
      ClosePending(state);
    } else {
      // Rebuild the Message Index records of the last intact chunk right after it.
      *cut = pending->end;
      crc = pending->crc_at_end;
      pending->index.message_index_offsets.clear();
      pending->index.message_index_length = 0;
      for (const auto& [channel, entries] : pending->entries) {
        pending->index.message_index_offsets[channel] = *cut + tail.size();
        internal::EncodeMessageIndex(&tail, channel, entries);
        ++report->message_indexes_rebuilt;
      }
      pending->index.message_index_length = tail.size();
      pending->indexed.clear();
      for (const auto& [channel, entries] : pending->entries) pending->indexed.insert(channel);
      ClosePending(state);
    }
  }
  crc = internal::Crc32Update(crc, tail.data(), tail.size());
  internal::EncodeDataEnd(&tail, crc);
  const Summary& summary = state->summary;
  Statistics& stats = state->stats;
  stats.schema_count = static_cast<uint16_t>(summary.schemas.size());
  stats.channel_count = static_cast<uint32_t>(summary.channels.size());
  stats.chunk_count = static_cast<uint32_t>(summary.chunk_indexes.size());
  for (const auto& [id, c] : summary.channels) stats.channel_message_counts[id];
  const std::vector<uint8_t> footer =
      internal::EncodeSummaryAndFooter(summary, stats, *cut + tail.size());
  tail.insert(tail.end(), footer.begin(), footer.end());
  return tail;
}

}  // namespace

RecoveryReport Recover(const std::string& path) {
  RecoveryReport report;
  if (IsCompleteAndValid(path, &report)) return report;

  const int raw_fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (raw_fd < 0) throw McapError(path + ": cannot open for recovery: " + std::strerror(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { close(fd); }
  } closer{raw_fd};
  const int fd = raw_fd;
  struct stat st;
  if (fstat(fd, &st) != 0) throw McapError(path + ": cannot stat: " + std::strerror(errno));
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  report.original_size = size;
  internal::RecordScanner scanner(fd, path, size, 8, internal::Crc32Update(0, kMagic, 8));
  CheckMagicAndHeader(fd, path, size, &scanner);

  ScanState state;
  ScanDataSection(path, &scanner, &state, &report);

  // Cut the file and append what is missing.
  uint64_t cut = 0;
  const std::vector<uint8_t> tail = BuildTail(&state, &report, &cut);
  if (ftruncate(fd, static_cast<off_t>(cut)) != 0) {
    throw McapError(path + ": cannot truncate to " + std::to_string(cut) + " bytes: " + std::strerror(errno));
  }
  PwriteAll(fd, path, cut, tail);
  if (fsync(fd) != 0) throw McapError(path + ": fsync failed: " + std::strerror(errno));
  report.recovered_size = cut + tail.size();
  report.bytes_dropped = size - cut;
  report.chunks = state.summary.chunk_indexes.size();
  report.messages = state.stats.message_count;
  return report;
}

}  // namespace mcap
}  // namespace terrain
