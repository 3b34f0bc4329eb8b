#pragma once
// Shared pieces of the libFuzzer targets (tests/fuzz/README.md): scratch files for the parsers
// that read paths, DDS samples decoded from arbitrary bytes, and the source tree location.
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <string>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "terrain/transport/type_support.h"

namespace terrain {
namespace fuzz {

// A directory of this process for scratch files: $TERRAIN_FUZZ_TMPDIR, else /dev/shm (no disk
// writes per execution), else $TMPDIR or /tmp; created on first use, one per process id.
const std::string& ScratchDirectory();

// Writes `size` bytes to ScratchDirectory()/name and returns the path. Aborts on I/O errors
// (a harness problem, not a finding).
std::string WriteScratchFile(const std::string& name, const uint8_t* data, size_t size);
std::string WriteScratchFile(const std::string& name, const std::string& bytes);
// Removes every file of the scratch directory (not the directory itself).
void ClearScratchDirectory();

// The source tree (TERRAIN_SOURCE_DIR at build time, overridable by the environment variable
// of the same name), for deploy/config and deploy/robots.
std::string SourcePath(const std::string& relative);

// Decodes `size` bytes as a serialized payload (4-byte CDR encapsulation header + body) of
// wire type T into `sample` with the type support our subscribers register for T
// (transport::DdsType<T>), exactly as a DataReader would. Returns false when the type support
// refuses the bytes.
template <typename T>
bool Deserialize(const uint8_t* data, size_t size, T* sample) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size + 1));
  std::copy(data, data + size, payload.data);
  payload.length = static_cast<uint32_t>(size);
  typename transport::DdsType<T>::PubSubType type;
  return type.deserialize(&payload, sample);
}

// The other direction, for seeds: the payload bytes of `sample` (empty on failure).
template <typename T>
std::string Serialize(const T& sample) {
  typename transport::DdsType<T>::PubSubType type;
  T copy = sample;
  const uint32_t bound = type.getSerializedSizeProvider(&copy)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(bound);
  if (!type.serialize(&copy, &payload)) return std::string();
  return std::string(reinterpret_cast<const char*>(payload.data), payload.length);
}

// Silences the project's logging below errors (the fuzzers would otherwise print a warning per
// rejected input); call once from LLVMFuzzerInitialize.
void QuietLogging();

}  // namespace fuzz
}  // namespace terrain
