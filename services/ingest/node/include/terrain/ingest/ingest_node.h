#pragma once
// The terrain-ingest node: paces frames from a FrameSource onto terrain/frames.
#include <cstdint>

#include "services/ingest/ingest_service_options.pb.h"
#include "terrain/ingest/frame_source.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"

namespace terrain {
namespace ingest {

struct IngestStats {
  uint64_t published = 0;
  uint64_t skipped = 0;       // bad frames, counted and logged, not fatal
  double seconds = 0.0;       // [s] from the first frame to the last
  bool interrupted = false;   // stopped by SIGINT/SIGTERM
  bool no_subscribers = false;  // gave up waiting for subscribers
};

// Publishes every frame of `source` (or options.max_frames) and returns. Progress lines at
// logging.progress_period_s. Stops early on shutdown.
IngestStats RunIngest(transport::Bus& bus, FrameSource& source,
                      const IngestServiceOptions& options, service::ServiceStatus& status);

}  // namespace ingest
}  // namespace terrain
