#pragma once
// MCAP writer: chunked, indexed, with a summary; optional zstd / lz4 chunk compression.
//
//   terrain::mcap::Writer writer("run.mcap", options);
//   uint16_t schema = writer.AddSchema("terrain::msg::slam::CameraPose", "omgidl", idl_text);
//   uint16_t channel = writer.AddChannel(schema, "terrain/camera_pose", "cdr", {{"qos_profile", "pose_stream"}});
//   writer.Write({channel, seq, log_time_ns, publish_time_ns, data, size});
//   writer.Close();   // DataEnd (data-section CRC), summary, summary offsets, footer (summary CRC)
//
// File layout: Magic, Header, then Schema/Channel records (outside chunks, written when added)
// and Chunk records each followed by its Message Index records; DataEnd; summary (Schemas,
// Channels, Statistics, Chunk Indexes); Summary Offsets; Footer; Magic. Each chunk is written
// and flushed to the operating system as soon as it is complete (and fdatasync'ed with
// `sync_each_chunk`), so a crash keeps every complete chunk; Recover() (reader.h) rebuilds the
// summary of such a file.
//
// Write errors (a full disk: ENOSPC; EIO): the call that meets one throws McapError naming the
// file, the offset and the OS error ("run.mcap: write failed at byte 81920: No space left on
// device"); the file is cut back to the end of its last complete chunk (the messages of the
// chunk being written are lost: every Write() since the last chunk was written), and the
// writer is failed:
// Write / AddSchema / AddChannel throw from then on. Close() then finishes the file there
// (DataEnd, summary, footer: a complete, valid MCAP file of everything before the error; the
// space of the cut chunk is usually enough for that). If even that fails, Close() throws and the
// file ends after its last complete chunk, which `terrain-recorder recover` makes readable.
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "terrain/mcap/records.h"

namespace terrain {
namespace mcap {

struct WriterOptions {
  Compression compression = Compression::kNone;
  int zstd_level = 1;                      // 1 (fast) .. 19
  uint64_t chunk_size = 4u << 20;          // close a chunk once its records reach this [bytes]
  bool sync_each_chunk = false;            // fdatasync after every chunk (power-loss safety)
  std::string profile;                     // Header.profile
  std::string library = "terrain-mcap 0.1";
};

struct OutgoingMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  Timestamp log_time = 0;      // [ns]
  Timestamp publish_time = 0;  // [ns]
  const uint8_t* data = nullptr;
  size_t size = 0;             // [bytes]
};

class Writer {
 public:
  // Creates (truncates) `path` and writes the magic and the Header. Throws McapError.
  Writer(const std::string& path, WriterOptions options = {});
  ~Writer();  // Close() if still open; errors are swallowed (call Close() to see them)
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Returns the new schema id (1, 2, ...). Written to the file at once.
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  // `schema_id` 0 means no schema. Returns the new channel id (1, 2, ...).
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic,
                      const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata);
  // Appends a message to the open chunk; writes the chunk when it reaches chunk_size.
  // Throws McapError on an unknown channel or an I/O error (then neither this message nor the
  // others of its chunk are in the file).
  void Write(const OutgoingMessage& message);
  // Writes the open chunk (if any) to the file (and fdatasyncs with sync_each_chunk). Does
  // nothing on a failed writer.
  void Flush();
  // Writes the open chunk, DataEnd, the summary and the footer, and closes the file. Throws
  // McapError when this call meets an I/O error (the file is then finished after its last
  // complete chunk) or when the file cannot be finished at all (see above).
  void Close();
  bool closed() const;
  // True after a write error; error() is its message.
  bool failed() const;
  const std::string& error() const;

  const std::string& path() const;
  // Bytes in the file so far (the open chunk is not counted) [bytes].
  uint64_t file_size() const;
  // Uncompressed bytes of records in the open chunk [bytes]; 0 right after a chunk was written
  // (every message accepted so far is in the file).
  uint64_t open_chunk_bytes() const;
  // Of the file: after a write error, only what is in the file.
  const Statistics& statistics() const;
  const Summary& summary() const;  // schemas, channels, chunk indexes written so far

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mcap
}  // namespace terrain
