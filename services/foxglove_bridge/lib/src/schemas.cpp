#include "terrain/foxglove_bridge/schemas.h"

#include <set>
#include <vector>

#include <google/protobuf/descriptor.pb.h>
#include <websocketpp/base64/base64.hpp>

namespace terrain {
namespace foxglove_bridge {
namespace {

void AddFile(const google::protobuf::FileDescriptor* file, std::set<std::string>* seen,
             google::protobuf::FileDescriptorSet* set) {
  if (!seen->insert(file->name()).second) return;
  for (int i = 0; i < file->dependency_count(); ++i) AddFile(file->dependency(i), seen, set);
  file->CopyTo(set->add_file());
}

}  // namespace

std::string FileDescriptorSet(const google::protobuf::Descriptor* descriptor) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  AddFile(descriptor->file(), &seen, &set);
  return set.SerializeAsString();
}

std::string FileDescriptorSetBase64(const google::protobuf::Descriptor* descriptor) {
  return websocketpp::base64_encode(FileDescriptorSet(descriptor));
}

void SetTimestamp(int64_t stamp_ns, google::protobuf::Timestamp* out) {
  if (stamp_ns < 0) stamp_ns = 0;
  out->set_seconds(stamp_ns / 1000000000);
  out->set_nanos(static_cast<int32_t>(stamp_ns % 1000000000));
}

}  // namespace foxglove_bridge
}  // namespace terrain
