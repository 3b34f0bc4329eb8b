#include "terrain/recorder/convert.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "terrain/mcap/reader.h"

namespace terrain {
namespace recorder {
namespace {

struct Key {
  std::string name, encoding, data;
  bool operator<(const Key& o) const {
    return std::tie(name, encoding, data) < std::tie(o.name, o.encoding, o.data);
  }
};

}  // namespace

ConvertReport ConvertRecording(const std::string& in, const std::string& out,
                               MessageDeriver& deriver, const ConvertOptions& options,
                               const ConvertProgress& progress) {
  struct stat in_stat {};
  if (stat(in.c_str(), &in_stat) != 0) {
    throw std::invalid_argument(in + ": cannot read the input: " + std::strerror(errno));
  }
  if (!S_ISREG(in_stat.st_mode)) throw std::invalid_argument(in + ": not a regular file");
  if (out.empty()) throw std::invalid_argument("no output file given");
  struct stat out_stat {};
  if (stat(out.c_str(), &out_stat) == 0) {
    if (out_stat.st_dev == in_stat.st_dev && out_stat.st_ino == in_stat.st_ino) {
      throw std::invalid_argument(out + " is the input file " + in +
                                  ": convert never overwrites its input (write to another file)");
    }
    if (!options.overwrite) {
      throw std::invalid_argument(out + " exists (--force replaces it)");
    }
  }

  mcap::Reader reader(in);  // magic, header, footer, summary CRC
  ConvertReport report;
  report.input_bytes = reader.file_size();
  const std::string partial = out + ".partial-" + std::to_string(getpid());
  try {
    mcap::Writer writer(partial, options.writer);
    std::map<Key, uint16_t> schemas;        // -> id in OUT
    std::map<uint16_t, uint16_t> channels;  // IN channel id -> OUT channel id (0: left out)
    std::vector<uint16_t> derived_ids;      // deriver channel index -> OUT id (0: not yet)
    std::vector<uint32_t> derived_sequences;
    const std::vector<ChannelSpec>& specs = deriver.Channels();
    derived_ids.assign(specs.size(), 0);
    derived_sequences.assign(specs.size(), 0);
    auto schema_id = [&](const std::string& name, const std::string& encoding,
                         const std::string& data) -> uint16_t {
      if (name.empty()) return 0;
      const Key key{name, encoding, data};
      auto it = schemas.find(key);
      if (it == schemas.end())
        it = schemas.emplace(key, writer.AddSchema(name, encoding, data)).first;
      return it->second;
    };
    std::vector<DerivedMessage> derived;
    auto write_derived = [&] {
      for (const DerivedMessage& d : derived) {
        if (d.channel >= specs.size()) continue;
        const ChannelSpec& spec = specs[d.channel];
        if (derived_ids[d.channel] == 0) {
          derived_ids[d.channel] =
              writer.AddChannel(schema_id(spec.schema_name, spec.schema_encoding, spec.schema_data),
                                spec.topic, spec.message_encoding, spec.metadata);
        }
        writer.Write({derived_ids[d.channel], derived_sequences[d.channel]++, d.log_time,
                      d.publish_time, reinterpret_cast<const uint8_t*>(d.payload.data()),
                      d.payload.size()});
        ++report.derived[spec.topic];
        report.derived_bytes[spec.topic] += d.payload.size();
      }
    };
    const uint64_t size = std::max<uint64_t>(1, reader.file_size());
    int next_tenth = 1;
    reader.ReadMessages([&](const mcap::Channel& channel, const mcap::MessageView& m) {
      auto c = channels.find(channel.id);
      if (c == channels.end()) {
        uint16_t id = 0;
        if (!IsDerivedChannel(channel.metadata)) {
          uint16_t schema = 0;
          const auto s = reader.summary().schemas.find(channel.schema_id);
          if (s != reader.summary().schemas.end()) {
            schema = schema_id(s->second.name, s->second.encoding, s->second.data);
          }
          id = writer.AddChannel(schema, channel.topic, channel.message_encoding, channel.metadata);
        }
        c = channels.emplace(channel.id, id).first;
      }
      if (c->second == 0) {
        ++report.derived_replaced;
        return true;
      }
      writer.Write({c->second, m.sequence, m.log_time, m.publish_time, m.data, m.size});
      ++report.messages_copied;
      derived.clear();
      deriver.Derive(channel.topic, m.log_time, m.publish_time, m.data, m.size, &derived);
      write_derived();
      if (progress && m.chunk_offset * 10 >= static_cast<uint64_t>(next_tenth) * size) {
        while (next_tenth < 10 && m.chunk_offset * 10 >= static_cast<uint64_t>(next_tenth) * size)
          ++next_tenth;
        progress(static_cast<double>(m.chunk_offset) / static_cast<double>(size),
                 report.messages_copied);
      }
      return true;
    });
    derived.clear();
    deriver.Finish(&derived);  // the last coarse grid
    write_derived();
    writer.Close();
    report.output_bytes = writer.file_size();
  } catch (...) {
    std::remove(partial.c_str());
    throw;
  }
  report.derive_errors = deriver.errors();
  struct stat partial_stat {};
  if (stat(partial.c_str(), &partial_stat) == 0) report.output_bytes = partial_stat.st_size;
  if (std::rename(partial.c_str(), out.c_str()) != 0) {
    const std::string error = std::strerror(errno);
    std::remove(partial.c_str());
    throw std::runtime_error(out + ": cannot rename " + partial + " to it: " + error);
  }
  if (progress) progress(1.0, report.messages_copied);
  return report;
}

}  // namespace recorder
}  // namespace terrain
