#include "terrain/recorder/recording.h"

#include <cstdio>

namespace terrain {
namespace recorder {

std::string SplitFileName(const std::string& path, bool split, size_t index) {
  if (!split) return path;
  std::string stem = path;
  std::string extension = ".mcap";
  const auto slash = path.rfind('/');
  const auto dot = path.rfind('.');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) {
    stem = path.substr(0, dot);
    extension = path.substr(dot);
  }
  char number[16];
  std::snprintf(number, sizeof(number), "_%03zu", index);
  return stem + number + extension;
}

bool IsDerivedChannel(const std::map<std::string, std::string>& metadata) {
  return metadata.count(kDerivedKey) > 0;
}

RecordingSink::RecordingSink(std::string path, SinkOptions options)
    : path_(std::move(path)), options_(std::move(options)),
      split_(options_.split_size_bytes > 0 || options_.split_duration_ns > 0) {
  OpenFile();  // fail early (unwritable directory) in the caller's thread
  if (options_.deriver) {
    for (const ChannelSpec& spec : options_.deriver->Channels()) {
      derived_channels_.push_back(AddChannel(spec));
    }
  }
  thread_ = std::thread([this] { Run(); });
}

RecordingSink::~RecordingSink() { Stop(); }

size_t RecordingSink::AddChannel(const ChannelSpec& spec) {
  std::lock_guard<std::mutex> lock(mutex_);
  channels_.push_back(spec);
  ChannelStats stats;
  stats.topic = spec.topic;
  stats_.push_back(stats);
  return channels_.size() - 1;
}

bool RecordingSink::Submit(size_t channel, uint64_t log_time, uint64_t publish_time,
                           std::vector<uint8_t> payload) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (channel >= stats_.size()) return false;
    ChannelStats& stats = stats_[channel];
    ++stats.received;
    if (!error_.empty()) {  // recording stopped at a write error
      ++stats.dropped;
      ++stats.write_failed;
      return false;
    }
    if (stopping_ || queue_.size() >= options_.queue_max_messages ||
        queued_bytes_ + payload.size() > options_.queue_capacity_bytes) {
      ++stats.dropped;
      return false;
    }
    queued_bytes_ += payload.size();
    queue_.push_back(Item{channel, log_time, publish_time, std::move(payload)});
  }
  cv_.notify_one();
  return true;
}

void RecordingSink::SetDdsLost(size_t channel, uint64_t lost) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (channel < stats_.size()) stats_[channel].dds_lost = lost;
}

void RecordingSink::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::vector<ChannelStats> RecordingSink::Stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

std::vector<std::string> RecordingSink::Files() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return files_;
}

size_t RecordingSink::queued_messages() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

uint64_t RecordingSink::queued_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_bytes_;
}

std::string RecordingSink::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

void RecordingSink::OpenFile() {
  std::string name;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    name = SplitFileName(path_, split_, files_.size());
  }
  writer_ = std::make_unique<mcap::Writer>(name, options_.writer);
  file_schemas_.clear();
  file_channels_.clear();
  file_has_messages_ = false;
  std::lock_guard<std::mutex> lock(mutex_);
  files_.push_back(name);
}

uint64_t RecordingSink::CloseFile() {
  if (!writer_) return 0;
  const std::unique_ptr<mcap::Writer> writer = std::move(writer_);
  try {
    writer->Close();
  } catch (const std::exception&) {
    if (!writer->failed()) unflushed_.clear();
    throw;
  }
  // Unless the writer failed (then they are lost), everything handed to it is in the file.
  if (!writer->failed()) unflushed_.clear();
  return writer->statistics().message_count;
}

void RecordingSink::StopAfterWriteError(const std::string& failure) {
  std::string message = failure;
  if (writer_) {
    const std::string name = writer_->path();
    const bool io_error = writer_->failed();
    try {
      const uint64_t kept = CloseFile();
      message += "; " + name + (io_error ? " was finished after its last complete chunk (" : " was closed (") +
                 std::to_string(kept) + " messages, readable)";
    } catch (const std::exception& e) {
      message = io_error ? std::string(e.what()) : failure + "; " + e.what();
    }
  }
  DropAfterError(message);
}

void RecordingSink::DropAfterError(const std::string& message) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [channel, unflushed] : unflushed_) {  // in the chunk that failed
    ChannelStats& stats = stats_[channel];
    stats.written -= unflushed.first;
    stats.bytes -= unflushed.second;
    stats.dropped += unflushed.first;
    stats.write_failed += unflushed.first;
  }
  unflushed_.clear();
  for (const Item& item : queue_) {  // never to be written
    ++stats_[item.channel].dropped;
    ++stats_[item.channel].write_failed;
  }
  queue_.clear();
  queued_bytes_ = 0;
  if (error_.empty()) error_ = message;
}

void RecordingSink::WriteItem(Item& item) {
  if (split_ && file_has_messages_) {
    const bool by_size = options_.split_size_bytes > 0 &&
                         writer_->file_size() + writer_->open_chunk_bytes() >= options_.split_size_bytes;
    const bool by_time = options_.split_duration_ns > 0 && item.log_time >= file_start_time_ &&
                         item.log_time - file_start_time_ >= options_.split_duration_ns;
    if (by_size || by_time) {
      CloseFile();
      OpenFile();
    }
  }
  if (!file_has_messages_) {
    file_start_time_ = item.log_time;
    file_has_messages_ = true;
  }
  auto it = file_channels_.find(item.channel);
  if (it == file_channels_.end()) {
    ChannelSpec spec;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      spec = channels_[item.channel];
    }
    uint16_t schema = 0;
    if (!spec.schema_name.empty()) {
      auto s = file_schemas_.find(spec.schema_name);
      if (s == file_schemas_.end()) {
        schema = writer_->AddSchema(spec.schema_name, spec.schema_encoding, spec.schema_data);
        file_schemas_[spec.schema_name] = schema;
      } else {
        schema = s->second;
      }
    }
    it = file_channels_.emplace(item.channel, writer_->AddChannel(schema, spec.topic, spec.message_encoding,
                                                                  spec.metadata)).first;
  }
  if (sequences_.size() <= item.channel) sequences_.resize(item.channel + 1, 0);
  writer_->Write({it->second, sequences_[item.channel]++, item.log_time, item.publish_time,
                  item.payload.data(), item.payload.size()});
}

bool RecordingSink::WriteCounted(Item& item) {
  bool ok = false;
  std::string failure;
  try {
    if (writer_) {
      WriteItem(item);
      ok = true;
    } else {
      failure = "no open file";
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  if (ok) {
    auto& unflushed = unflushed_[item.channel];
    ++unflushed.first;
    unflushed.second += item.payload.size();
    if (writer_->open_chunk_bytes() == 0) unflushed_.clear();  // a chunk was just written
    std::lock_guard<std::mutex> lock(mutex_);
    ChannelStats& stats = stats_[item.channel];
    ++stats.written;
    stats.bytes += item.payload.size();
    return true;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_[item.channel].dropped;
    ++stats_[item.channel].write_failed;
  }
  StopAfterWriteError(failure);
  return false;
}

void RecordingSink::WriteDerived(const Item& source) {
  auto topic = topics_.find(source.channel);
  if (topic == topics_.end()) {
    std::lock_guard<std::mutex> lock(mutex_);
    topic = topics_.emplace(source.channel, channels_[source.channel].topic).first;
  }
  derived_.clear();
  options_.deriver->Derive(topic->second, source.log_time, source.publish_time,
                           source.payload.data(), source.payload.size(), &derived_);
  WriteDerivedMessages();
}

void RecordingSink::WriteDerivedMessages() {
  for (DerivedMessage& d : derived_) {
    if (d.channel >= derived_channels_.size()) continue;
    Item item{derived_channels_[d.channel], d.log_time, d.publish_time,
              std::vector<uint8_t>(d.payload.begin(), d.payload.end())};
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_[item.channel].received;
      if (!error_.empty()) {  // a write error stopped the recording
        ++stats_[item.channel].dropped;
        ++stats_[item.channel].write_failed;
        continue;
      }
    }
    if (!WriteCounted(item)) return;
  }
}

void RecordingSink::Run() {
  while (true) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stopping and drained
      item = std::move(queue_.front());
      queue_.pop_front();
      queued_bytes_ -= item.payload.size();
    }
    if (WriteCounted(item) && options_.deriver) WriteDerived(item);
  }
  if (options_.deriver) {  // what the deriver still holds (the last coarse grid)
    derived_.clear();
    options_.deriver->Finish(&derived_);
    WriteDerivedMessages();
  }
  try {
    CloseFile();
  } catch (const std::exception& e) {
    DropAfterError(e.what());
  }
}

}  // namespace recorder
}  // namespace terrain
