#include "terrain/ingest/ingest_node.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>

#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/ingest/conversions.h"
#include "terrain/transport/publisher.h"

namespace terrain {
namespace ingest {

using Clock = std::chrono::steady_clock;

IngestStats RunIngest(transport::Bus& bus, FrameSource& source,
                      const IngestServiceOptions& options, service::ServiceStatus& status) {
  const IngestOptions& o = options.ingest();
  transport::Publisher<msg::sensor::RgbdFrame> frames(bus, transport::topics::kFrames,
                                                 o.frames_qos_profile());
  IngestStats stats;
  if (o.loop() && source.size() == 0) throw std::invalid_argument("ingest: cannot loop over an empty source");
  const size_t first = static_cast<size_t>(std::max(0, o.first_frame()));
  if (first > 0 && first >= source.size()) {
    throw std::invalid_argument("ingest: first_frame " + std::to_string(first) + " is beyond the source's " +
                                std::to_string(source.size()) + " frames");
  }
  const size_t remaining = source.size() - first;  // of the first pass
  const size_t total = o.loop() ? (o.max_frames() > 0 ? static_cast<size_t>(o.max_frames()) : SIZE_MAX)
                                : (o.max_frames() > 0 ? std::min<size_t>(remaining, o.max_frames()) : remaining);
  const std::string total_text = o.loop() && o.max_frames() == 0 ? std::string("(looping)") : std::to_string(total);
  const std::string pace = o.max_rate()                ? " as fast as subscribers take them"
                           : o.fixed_rate_hz() > 0 ? " at " + std::to_string(o.fixed_rate_hz()) + " frames/s"
                                                   : " at " + std::to_string(o.rate_factor()) + "x the recorded rate";
  log::Info("ingest") << "source " << source.name() << ": " << source.size() << " frames, publishing "
                      << total_text << (first > 0 ? " from frame " + std::to_string(first) : "") << (o.loop() ? " in a loop" : "") << pace
                      << " (QoS " << o.frames_qos_profile() << ")";
  if (o.min_subscribers() > 0) {
    log::Info("ingest") << "waiting for " << o.min_subscribers() << " subscriber(s) of "
                        << transport::topics::kFrames.name;
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(o.subscriber_timeout_s()));
    while (frames.MatchedSubscribers() < static_cast<size_t>(o.min_subscribers())) {
      if (ShutdownRequested()) {
        stats.interrupted = true;
        return stats;
      }
      if (o.subscriber_timeout_s() > 0 && Clock::now() >= deadline) {
        log::Error("ingest") << "no subscriber after " << o.subscriber_timeout_s() << " s";
        stats.no_subscribers = true;
        return stats;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  status.SetState(terrain::msg::system::SERVICE_RUNNING);
  const auto ack_timeout = std::chrono::milliseconds(static_cast<int64_t>(o.ack_timeout_s() * 1000));
  const auto progress_period = std::chrono::duration<double>(options.logging().progress_period_s());
  const auto start = Clock::now();
  auto last_progress = start;
  int64_t first_stamp = 0;
  bool have_first = false;
  msg::sensor::RgbdFrame message;
  for (size_t i = 0; i < total; ++i) {
    if (ShutdownRequested()) {
      stats.interrupted = true;
      break;
    }
    std::string error;
    const size_t index = (first + i) % source.size();  // the source's frame (looping)
    std::optional<dataset::Frame> frame = source.Read(index, &error);
    if (!frame) {
      ++stats.skipped;
      status.Add("frames_skipped");
      status.ReportError(error);
      log::Warn("ingest") << "skipping frame " << index << ": " << error;
      continue;
    }
    if (!o.max_rate() && o.fixed_rate_hz() > 0) {
      const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(static_cast<double>(i) / o.fixed_rate_hz()));
      while (Clock::now() < due && !ShutdownRequested()) {
        std::this_thread::sleep_for(std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(20)));
      }
    } else if (!o.max_rate()) {
      if (!have_first) {
        first_stamp = frame->stamp_ns;
        have_first = true;
      }
      const double offset_s = static_cast<double>(frame->stamp_ns - first_stamp) * 1e-9 / o.rate_factor();
      const auto due = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(offset_s));
      while (Clock::now() < due && !ShutdownRequested()) {
        std::this_thread::sleep_for(std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(20)));
      }
    }
    ToMessage(*frame, source.camera(), stats.published, first + i, source.name(), &message);
    try {
      frames.Write(message);
    } catch (const std::exception& e) {
      status.ReportError(e.what());
      log::Error("ingest") << "frame " << i << ": " << e.what();
      continue;
    }
    if (o.max_rate() && !frames.WaitForAcknowledgments(ack_timeout)) {
      log::Warn("ingest") << "frame " << i << " not acknowledged within " << o.ack_timeout_s() << " s";
      status.Add("frames_unacknowledged");
    }
    ++stats.published;
    status.CountWork();
    if (progress_period.count() > 0 && Clock::now() - last_progress >= progress_period) {
      last_progress = Clock::now();
      const double elapsed = std::chrono::duration<double>(last_progress - start).count();
      log::Info("ingest") << "published " << stats.published << "/" << total_text << " frames ("
                          << (elapsed > 0 ? stats.published / elapsed : 0.0) << " frames/s), skipped "
                          << stats.skipped;
    }
  }
  stats.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!frames.WaitForAcknowledgments(std::chrono::milliseconds(static_cast<int64_t>(o.drain_timeout_s() * 1000)))) {
    log::Warn("ingest") << "not every frame was acknowledged before exit";
  }
  log::Info("ingest") << "done: published " << stats.published << " frames in " << stats.seconds
                      << " s, skipped " << stats.skipped;
  return stats;
}

}  // namespace ingest
}  // namespace terrain
