#pragma once
// The recording side of terrain-recorder without DDS: a bounded queue filled from any thread
// (the DDS callbacks) that never blocks, and a writer thread that drains it into MCAP files,
// splitting them by size or duration. Every message that cannot be queued is counted per
// channel, never dropped silently.
//
// A write error (full disk: ENOSPC; EIO) stops the recording for good, without retrying: the
// current file is finished at once after its last complete chunk (a valid MCAP file of
// everything before the error; if even that fails, `terrain-recorder recover` restores it), and
// error() names the file and the OS error. The messages of the chunk that failed, those still
// queued and every later one are counted as dropped and write_failed. No retry, because a disk
// rarely frees itself during a run, and a recording that goes on after a gap looks complete
// when it is not; the operator frees space and starts a new recording.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "terrain/mcap/writer.h"

namespace terrain {
namespace recorder {

// A channel of the recording: topic, message encoding and the schema of its type.
struct ChannelSpec {
  std::string topic;
  std::string schema_name;       // e.g. "terrain::msg::sensor::RgbdFrame"
  std::string schema_encoding;   // "omgidl" ("protobuf" for derived channels)
  std::string schema_data;       // self-contained IDL text (a FileDescriptorSet for protobuf)
  std::string message_encoding;  // "cdr" ("protobuf" for derived channels)
  std::map<std::string, std::string> metadata;
};

// Channel metadata of a derived channel: kDerivedKey names what derived it ("foxglove"),
// kDerivedFromKey the recorded topic it comes from. Replay never publishes a derived channel;
// convert replaces them.
inline constexpr const char* kDerivedKey = "terrain_derived";
inline constexpr const char* kDerivedFromKey = "derived_from";
bool IsDerivedChannel(const std::map<std::string, std::string>& metadata);

// A message on a derived channel.
struct DerivedMessage {
  size_t channel = 0;         // index into MessageDeriver::Channels()
  uint64_t log_time = 0;      // [ns]
  uint64_t publish_time = 0;  // [ns]
  std::string payload;
};

// Derives messages of other channels from recorded ones (e.g. Foxglove's schemas from the CDR
// samples: terrain/recorder/foxglove_channels.h). Called from one thread at a time, for every
// recorded message in file order.
class MessageDeriver {
 public:
  virtual ~MessageDeriver() = default;
  // The derived channels (each with kDerivedKey in its metadata); DerivedMessage::channel
  // indexes this list.
  virtual const std::vector<ChannelSpec>& Channels() const = 0;
  // Appends what `topic`'s message (`data`, `size` bytes as recorded) derives to `out`. Never
  // throws: a sample it cannot convert is counted in errors() (and logged).
  virtual void Derive(const std::string& topic, uint64_t log_time, uint64_t publish_time,
                      const uint8_t* data, size_t size, std::vector<DerivedMessage>* out) = 0;
  virtual uint64_t errors() const = 0;  // recorded samples that could not be converted
  // After the last recorded message: appends what is still pending (e.g. the whole-map coarse
  // grid of the last tiles, which Derive emits at most once per period). Never throws.
  virtual void Finish(std::vector<DerivedMessage>* out) { (void)out; }
};

struct SinkOptions {
  mcap::WriterOptions writer;
  uint64_t queue_capacity_bytes = 512ull << 20;  // [bytes]
  size_t queue_max_messages = 200000;
  uint64_t split_size_bytes = 0;      // [bytes], 0 = no split by size
  uint64_t split_duration_ns = 0;     // [ns], 0 = no split by duration
  // Derived channels (record --foxglove), null: none. Runs on the writer thread, after each
  // recorded message is written; its messages follow their source in the file and count in the
  // statistics under their own topics (never queued, so never dropped for a full queue).
  std::shared_ptr<MessageDeriver> deriver;
};

struct ChannelStats {
  std::string topic;
  uint64_t received = 0;      // handed to Submit
  uint64_t written = 0;       // in the files
  uint64_t dropped = 0;       // queue full or write error: not in the files
  uint64_t write_failed = 0;  // of those dropped: because of the write error (in the chunk that
                              // failed, queued at the error, or received after it)
  uint64_t dds_lost = 0;      // samples the DDS reader reported lost (before the recorder saw them)
  uint64_t bytes = 0;         // payload bytes written [bytes]
};

// "run.mcap", split enabled, index 3 -> "run_003.mcap"; split disabled -> "run.mcap".
std::string SplitFileName(const std::string& path, bool split, size_t index);

class RecordingSink {
 public:
  // Opens the first file (throws mcap::McapError) and starts the writer thread.
  RecordingSink(std::string path, SinkOptions options);
  ~RecordingSink();  // Stop()
  RecordingSink(const RecordingSink&) = delete;
  RecordingSink& operator=(const RecordingSink&) = delete;

  // Thread-safe. Returns the channel index for Submit.
  size_t AddChannel(const ChannelSpec& spec);
  // Never blocks. Returns false (and counts the drop) when the queue is full or the writer
  // failed. `log_time` and `publish_time` [ns].
  bool Submit(size_t channel, uint64_t log_time, uint64_t publish_time, std::vector<uint8_t> payload);
  void SetDdsLost(size_t channel, uint64_t lost);
  // Writes everything queued, closes the file(s) and stops the thread. Idempotent.
  void Stop();

  std::vector<ChannelStats> Stats() const;
  std::vector<std::string> Files() const;
  size_t queued_messages() const;
  uint64_t queued_bytes() const;  // [bytes]
  // Empty while writing works; the I/O error otherwise (recording stopped; later messages are
  // dropped), e.g. "run.mcap: write failed at byte 81920: No space left on device; run.mcap was
  // finished after its last complete chunk (1234 messages, readable)".
  std::string error() const;

 private:
  struct Item {
    size_t channel;
    uint64_t log_time;
    uint64_t publish_time;
    std::vector<uint8_t> payload;
  };
  void Run();
  // Writes `item` and counts it; false after a write error (the recording is stopped then).
  bool WriteCounted(Item& item);
  void WriteDerived(const Item& source);
  void WriteDerivedMessages();  // derived_ (from Derive or Finish)
  void WriteItem(Item& item);
  void StopAfterWriteError(const std::string& failure);
  void DropAfterError(const std::string& message);
  void OpenFile();
  // Closes the current file; returns the messages in it. Throws when it cannot be finished.
  uint64_t CloseFile();

  std::string path_;
  SinkOptions options_;
  bool split_;
  mutable std::mutex mutex_;  // queue, channels, stats, files, error
  std::condition_variable cv_;
  std::deque<Item> queue_;
  uint64_t queued_bytes_ = 0;
  bool stopping_ = false;
  std::vector<ChannelSpec> channels_;
  std::vector<ChannelStats> stats_;
  std::vector<std::string> files_;
  std::string error_;
  // Writer-thread state.
  std::unique_ptr<mcap::Writer> writer_;
  std::map<std::string, uint16_t> file_schemas_;  // schema name -> id in the current file
  std::map<size_t, uint16_t> file_channels_;      // channel index -> id in the current file
  std::vector<uint32_t> sequences_;
  std::vector<size_t> derived_channels_;  // deriver channel index -> channel index
  std::map<size_t, std::string> topics_;  // channel index -> topic (writer thread's copy)
  std::vector<DerivedMessage> derived_;
  // Per channel: messages (and payload bytes) handed to the writer since its last complete
  // chunk, counted as written; a write error moves them to dropped.
  std::map<size_t, std::pair<uint64_t, uint64_t>> unflushed_;
  uint64_t file_start_time_ = 0;
  bool file_has_messages_ = false;
  std::thread thread_;
};

}  // namespace recorder
}  // namespace terrain
