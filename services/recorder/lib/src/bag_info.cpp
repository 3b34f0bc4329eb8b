#include "terrain/recorder/bag_info.h"

#include <ctime>
#include <iomanip>
#include <map>
#include <sstream>

#include "terrain/mcap/reader.h"

namespace terrain {
namespace recorder {
namespace {

std::string FormatTime(uint64_t ns) {
  const std::time_t seconds = static_cast<std::time_t>(ns / 1000000000ULL);
  std::tm tm{};
  gmtime_r(&seconds, &tm);
  char buffer[64];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%d %H:%M:%S", &tm);
  std::ostringstream out;
  out << buffer << "." << std::setw(9) << std::setfill('0') << ns % 1000000000ULL << " UTC (" << ns
      << " ns)";
  return out.str();
}

}  // namespace

std::string FormatBytes(uint64_t bytes) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1);
  if (bytes < 1024) {
    out << bytes << " B";
  } else if (bytes < (1ull << 20)) {
    out << bytes / 1024.0 << " KiB";
  } else if (bytes < (1ull << 30)) {
    out << bytes / 1048576.0 << " MiB";
  } else {
    out << bytes / 1073741824.0 << " GiB";
  }
  return out.str();
}

BagInfo ReadBagInfo(const std::string& path, bool full_scan) {
  mcap::Reader reader(path);
  BagInfo info;
  info.path = path;
  info.file_size = reader.file_size();
  info.library = reader.header().library;
  std::map<uint16_t, uint64_t> bytes;
  std::map<uint16_t, uint64_t> counts;
  if (full_scan) {
    reader.Validate();
    info.validated = true;
    reader.ReadMessages([&](const mcap::Channel& c, const mcap::MessageView& m) {
      bytes[c.id] += m.size;
      ++counts[c.id];
      return true;
    });
  }
  const mcap::Statistics stats = reader.ComputeStatistics();
  if (!full_scan) counts = stats.channel_message_counts;
  info.start_time = stats.message_start_time;
  info.end_time = stats.message_end_time;
  info.duration_s = stats.message_count > 0 ? (stats.message_end_time - stats.message_start_time) * 1e-9 : 0.0;
  info.messages = stats.message_count;
  const mcap::Summary& summary = reader.summary();
  info.chunks = summary.chunk_indexes.size();
  for (const auto& index : summary.chunk_indexes) {
    const std::string c = index.compression.empty() ? "none" : index.compression;
    info.compression = info.compression.empty() || info.compression == c ? c : "mixed";
    info.uncompressed_bytes += index.uncompressed_size;
    info.compressed_bytes += index.compressed_size;
  }
  if (info.compression.empty()) info.compression = "none";
  for (const auto& [id, channel] : summary.channels) {
    TopicInfoLine line;
    line.topic = channel.topic;
    const auto schema = summary.schemas.find(channel.schema_id);
    line.type = schema != summary.schemas.end() ? schema->second.name : "";
    line.encoding = channel.message_encoding;
    const auto qos = channel.metadata.find("qos_profile");
    line.qos_profile = qos != channel.metadata.end() ? qos->second : "";
    line.count = counts.count(id) ? counts.at(id) : 0;
    line.bytes = bytes.count(id) ? bytes.at(id) : 0;
    line.rate_hz = info.duration_s > 0 ? line.count / info.duration_s : 0.0;
    info.topics.push_back(line);
  }
  return info;
}

std::string FormatBagInfo(const BagInfo& info) {
  std::ostringstream out;
  auto row = [&](const std::string& name) -> std::ostream& {
    out << std::left << std::setw(19) << (name + ":") << std::right;
    return out;
  };
  row("Files") << info.path << "\n";
  row("Bag size") << FormatBytes(info.file_size) << "\n";
  row("Storage id") << "mcap (written by " << info.library << ")\n";
  row("Duration") << std::fixed << std::setprecision(3) << info.duration_s << " s\n";
  if (info.messages > 0) {
    row("Start") << FormatTime(info.start_time) << "\n";
    row("End") << FormatTime(info.end_time) << "\n";
  }
  row("Messages") << info.messages << "\n";
  row("Chunks") << info.chunks << " (" << info.compression << "), " << FormatBytes(info.uncompressed_bytes)
                << " of records stored in " << FormatBytes(info.compressed_bytes) << "\n";
  row("Integrity") << (info.validated ? "every record and CRC checked" : "not checked (summary only)") << "\n";
  row("Topic information");
  bool first = true;
  for (const auto& t : info.topics) {
    if (!first) out << std::string(19, ' ');
    first = false;
    out << "Topic: " << t.topic << " | Type: " << t.type << " | Count: " << t.count << " | Rate: "
        << std::fixed << std::setprecision(2) << t.rate_hz << " Hz";
    if (info.validated) out << " | Size: " << FormatBytes(t.bytes);
    out << " | QoS: " << (t.qos_profile.empty() ? "-" : t.qos_profile) << " | Serialization: " << t.encoding << "\n";
  }
  if (info.topics.empty()) out << "(none)\n";
  return out.str();
}

}  // namespace recorder
}  // namespace terrain
