#pragma once
// `terrain-recorder convert IN OUT`: a copy of a recording with derived channels added (e.g.
// Foxglove's schemas, terrain/recorder/foxglove_channels.h), without DDS. Every schema, channel
// and message of IN is copied unchanged (same sequence numbers and times, file order), each
// message followed by what the deriver makes of it; derived channels already in IN (an earlier
// convert or record --foxglove) are left out and derived again. IN is only read.
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "terrain/mcap/writer.h"
#include "terrain/recorder/recording.h"

namespace terrain {
namespace recorder {

struct ConvertOptions {
  mcap::WriterOptions writer;
  bool overwrite = false;  // replace an existing OUT (never IN itself)
};

struct ConvertReport {
  uint64_t input_bytes = 0;                       // [bytes]
  uint64_t output_bytes = 0;                      // [bytes]
  uint64_t messages_copied = 0;                   // recorded messages copied
  uint64_t derived_replaced = 0;                  // messages of IN's derived channels left out
  uint64_t derive_errors = 0;                     // recorded samples the deriver could not convert
  std::map<std::string, uint64_t> derived;        // derived topic -> messages written
  std::map<std::string, uint64_t> derived_bytes;  // derived topic -> payload bytes [bytes]
};

// `fraction` of IN read (0..1, by file offset), messages copied so far.
using ConvertProgress = std::function<void(double fraction, uint64_t messages)>;

// Writes OUT next to itself as "OUT.partial-<pid>" and renames it to OUT at the end, so OUT is
// either the complete copy or untouched; the partial file is removed on any error. Throws
// std::invalid_argument when IN does not exist, OUT is IN (also through a link), or OUT exists
// without `overwrite`; mcap::McapError naming the file, record and offset when IN is not a
// complete, intact MCAP file (truncated: `terrain-recorder recover` it first) or OUT cannot be
// written. `progress` (may be empty) is called after each tenth of IN and at the end.
ConvertReport ConvertRecording(const std::string& in, const std::string& out,
                               MessageDeriver& deriver, const ConvertOptions& options,
                               const ConvertProgress& progress);

}  // namespace recorder
}  // namespace terrain
