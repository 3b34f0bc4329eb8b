#pragma once
// MCAP reader that checks every CRC it can (chunk data, data section, summary), and the
// recovery of files cut short.
//
//   terrain::mcap::Reader reader("run.mcap");             // magic, header, footer, summary
//   reader.ReadMessages([&](const Channel& c, const MessageView& m) { ...; return true; });
//   ValidationReport report = reader.Validate();            // every record, every CRC
//
// Every problem is a McapError naming the file, the record and its offset; nothing in a file
// can make the reader crash, and no size field can make it take memory: a record takes at most
// its bytes in the file, a chunk about twice what its data really decompresses to.
#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>

#include "terrain/mcap/records.h"

namespace terrain {
namespace mcap {

struct ReadOptions {
  Timestamp start_time = 0;                   // skip messages with log_time < start_time [ns]
  Timestamp end_time = UINT64_MAX;            // skip messages with log_time > end_time [ns]
  std::set<std::string> topics;               // empty: every topic
  // Check the data-section CRC of DataEnd (only when the whole data section is read, i.e.
  // no chunk is skipped by start_time).
  bool check_data_crc = true;
};

struct ValidationReport {
  uint64_t records = 0;          // records in the file, chunk contents included
  uint64_t chunks = 0;
  uint64_t messages = 0;
  uint64_t message_indexes = 0;  // Message Index records checked against their chunks
  bool data_crc_checked = false;     // DataEnd carried a CRC and it matched
  bool summary_crc_checked = false;  // Footer carried a CRC and it matched
};

class Reader {
 public:
  // Opens `path`, checks the leading magic and the Header, the trailing magic and Footer,
  // reads the summary and checks its CRC. Throws McapError ("not an MCAP file", "truncated:
  // no footer (the file was cut short; run `terrain-recorder recover`)", CRC mismatch...).
  explicit Reader(const std::string& path);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  const std::string& path() const;
  uint64_t file_size() const;  // [bytes]
  const Header& header() const;
  // From the summary section (empty if the file has none: then the first ReadMessages pass
  // fills schemas and channels as it meets them).
  const Summary& summary() const;
  // The statistics of the summary, or computed by a full scan when the file has none.
  Statistics ComputeStatistics();

  // Calls `on_message` for each message in file order (chunk by chunk) that passes `options`;
  // stop early by returning false. Chunk CRCs are always checked; returns the number of
  // messages delivered.
  using MessageCallback = std::function<bool(const Channel& channel, const MessageView& message)>;
  uint64_t ReadMessages(const MessageCallback& on_message, const ReadOptions& options = {});

  // Reads every record and checks: record framing, chunk CRCs and decompression, every
  // Message Index against its chunk, the data-section CRC, the summary CRC, and the summary
  // (chunk indexes, statistics, schemas, channels) against the data section.
  ValidationReport Validate();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct RecoveryReport {
  bool was_complete = false;       // the file was already valid; nothing changed
  uint64_t original_size = 0;      // [bytes]
  uint64_t recovered_size = 0;     // [bytes]
  uint64_t bytes_dropped = 0;      // of the original file after the last intact chunk [bytes]
  uint64_t chunks = 0;             // chunks kept
  uint64_t messages = 0;           // messages kept
  uint64_t message_indexes_rebuilt = 0;
  std::string stop_reason;         // why the scan stopped, e.g. "Chunk record at offset 81920: truncated"
};

// Makes a file cut short at any offset (or damaged after some point) a valid MCAP file again,
// in place: keeps everything up to the last intact chunk (and the schema / channel records
// before the damage), rebuilds the Message Indexes of that chunk if needed, and writes a new
// DataEnd, summary and footer. Throws McapError if the file is not MCAP at all (bad magic or
// header), or on I/O errors.
RecoveryReport Recover(const std::string& path);

}  // namespace mcap
}  // namespace terrain
