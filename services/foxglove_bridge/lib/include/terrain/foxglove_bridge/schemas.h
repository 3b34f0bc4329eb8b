#pragma once
// Foxglove schemas as advertised: a protobuf message type's FileDescriptorSet (its .proto file
// and every file it imports, dependencies first), base64 encoded, as the Foxglove WebSocket
// protocol and MCAP expect for schemaEncoding "protobuf".
#include <cstdint>
#include <string>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/timestamp.pb.h>

#include "terrain/foxglove_bridge/ws_server.h"

namespace terrain {
namespace foxglove_bridge {

// Serialized google.protobuf.FileDescriptorSet of `descriptor`'s file and its imports.
std::string FileDescriptorSet(const google::protobuf::Descriptor* descriptor);
// The same, base64 (the `schema` of an advertised protobuf channel).
std::string FileDescriptorSetBase64(const google::protobuf::Descriptor* descriptor);

// A protobuf channel of message type T (e.g. foxglove::Grid) on `topic`.
template <typename T>
ChannelSpec ProtobufChannel(const std::string& topic, bool droppable = true) {
  ChannelSpec spec;
  spec.topic = topic;
  spec.encoding = "protobuf";
  spec.schema_name = T::descriptor()->full_name();
  spec.schema = FileDescriptorSetBase64(T::descriptor());
  spec.schema_encoding = "protobuf";
  spec.droppable = droppable;
  return spec;
}

// `stamp_ns` [ns since the epoch] as a protobuf Timestamp (negative: 0).
void SetTimestamp(int64_t stamp_ns, google::protobuf::Timestamp* out);

}  // namespace foxglove_bridge
}  // namespace terrain
