#pragma once
// A Bus (bus.h) that delivers within one process: no network, no DDS domain, no discovery
// delay. For node unit tests (Drake's DrakeMockLcm is the model): a test builds a node on an
// InProcessBus, writes its inputs, waits with WaitUntilIdle() (no sleeps), calls the node's
// Process() and reads what it published.
//
// What it keeps of DDS, so that a node behaves as on a Participant:
//  - every sample is serialised and deserialised with the topic's generated type support
//    (the same CDR bytes as on the wire; the reader owns its copy);
//  - durability and history come from the same profiles file (deploy/dds/profiles.xml):
//    a TRANSIENT_LOCAL reader gets what TRANSIENT_LOCAL writers of its topic retained,
//    KEEP_LAST depth per instance (keyed topics: per key; Unregister drops the key's samples);
//  - callbacks run on one delivery thread, never concurrently for one reader, in write order;
//    readers without a callback queue samples (KEEP_LAST depth per instance) for Take().
// What it does not model: losses (best-effort delivers everything), QoS compatibility,
// deadlines and liveliness, and content filters (a reader with a filter expression throws
// TransportError: test sharded readers over DDS).
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "terrain/transport/bus.h"

namespace terrain {
namespace transport {

class InProcessBus final : public Bus {
 public:
  // `profiles_file` empty: DefaultProfilesFile() (participant.h). Throws TransportError when
  // the file cannot be loaded.
  explicit InProcessBus(const std::string& profiles_file = "");
  // Stops the delivery thread; samples not yet delivered are dropped. Endpoints made from the
  // bus must be destroyed before it.
  ~InProcessBus() override;
  InProcessBus(const InProcessBus&) = delete;
  InProcessBus& operator=(const InProcessBus&) = delete;

  std::unique_ptr<WriterEndpoint> CreateWriter(const std::string& topic_name,
                                               eprosima::fastdds::dds::TypeSupport type,
                                               const std::string& qos_profile) override;
  std::unique_ptr<ReaderEndpoint> CreateReader(const std::string& topic_name,
                                               eprosima::fastdds::dds::TypeSupport type,
                                               const std::string& qos_profile,
                                               const ContentFilter* filter,
                                               RawSampleCallback on_sample) override;

  // Blocks until every sample written so far, and every sample the callbacks write in turn,
  // has been delivered and no callback runs. False when `timeout` passed first. Never call it
  // from a callback of this bus (it would wait for itself until `timeout`).
  bool WaitUntilIdle(std::chrono::milliseconds timeout = std::chrono::seconds(30));

  uint64_t samples_written() const;    // Write() calls on every writer of the bus
  uint64_t samples_delivered() const;  // callback invocations plus samples queued for Take()

  class Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace transport
}  // namespace terrain
