// A full disk while snapshotting or recording ("Hardening"): every case runs on a
// small tmpfs of its own that really fills up (mount needs root: CI runs as root; skipped
// otherwise).
//   - octree snapshot (SemanticMap::SaveSnapshot): a first snapshot fits; with the disk filled
//     to different levels (no room for octree.ot.tmp; room for it but not for map_state.pb.tmp)
//     the next one fails with the file and "No space left on device", leaves no temporary
//     file, and the previous snapshot restores with the same content digest (library and
//     `terrain digest`); with space again the new one is written.
//   - grid snapshot (grid_server::WriteGridSnapshot): the same.
//   - terrain-recorder recording a stream of frames from terrain-recorder-peer into a tmpfs
//     that fills up: the recorder logs the error at ERROR, reports it in its heartbeat (state
//     FAILED), keeps running until stopped, exits 1 telling how many messages were lost, and
//     the file holds exactly the messages before the error as a complete MCAP file.
// Also without root: SIGKILL at random moments of repeated octree snapshots never leaves a
// directory that restores to anything but one of the two saved maps.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <random>
#include <regex>
#include <thread>

#include "terrain/core/logging.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/mcap/reader.h"
#include "terrain/octree/map_files.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/raw_topic.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"
#include "terrain/transport/type_support.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using testing::ChildProcess;

constexpr const char* kNoSpace = "No space left on device";

// A tmpfs of `size` bytes mounted on a fresh directory; unmounted (lazily, so a file still
// open elsewhere cannot keep it) and removed when the object goes, also when a test fails.
class Tmpfs {
 public:
  Tmpfs(const std::string& name, uint64_t size) : dir_(::testing::TempDir() + "/disk_full_" + name) {
    umount2(dir_.c_str(), MNT_DETACH);  // a mount left by a killed earlier run
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string options = "size=" + std::to_string(size);
    if (mount("tmpfs", dir_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, options.c_str()) != 0) {
      error_ = "mount -t tmpfs -o " + options + " tmpfs " + dir_ + ": " + std::strerror(errno);
    } else {
      mounted_ = true;
    }
  }
  ~Tmpfs() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }
  const std::string& dir() const { return dir_; }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }

  uint64_t FreeBytes() const {
    struct statvfs s {};
    statvfs(dir_.c_str(), &s);
    return static_cast<uint64_t>(s.f_bavail) * s.f_frsize;
  }
  // Writes a filler file until at most `leave` bytes [bytes] are free.
  void Fill(uint64_t leave) {
    const int fd = ::open(path("filler").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    ASSERT_GE(fd, 0) << std::strerror(errno);
    std::vector<char> block(4096, 'f');
    while (FreeBytes() > leave) {
      if (::write(fd, block.data(), block.size()) <= 0) break;  // ENOSPC: full
    }
    ::close(fd);
  }
  void Unfill() { fs::remove(path("filler")); }

 private:
  std::string dir_;
  bool mounted_ = false;
  std::string error_;
};

#define SKIP_UNLESS_ROOT()                                                                    \
  if (geteuid() != 0) GTEST_SKIP() << "needs root to mount a tmpfs (CI runs as root)";

uint64_t PageUp(uint64_t bytes) { return (bytes + 4095) / 4096 * 4096; }

// The files of a directory whose name ends in ".tmp".
std::vector<std::string> TempFiles(const std::string& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) found.push_back(name);
  }
  return found;
}

std::string Hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// `terrain digest` of an octree snapshot directory or a grid snapshot file (its JSON).
std::string Digest(const std::string& what, const std::string& path) {
  std::string out, err;
  const int code = testing::RunCommand({testing::BinDir() + "/terrain", "digest", what, path, "--json"}, &out, &err, 120s);
  EXPECT_EQ(code, 0) << err;
  return out;
}

// --- Octree snapshots ---------------------------------------------------------------------

octree::OctreeOptions OctreeOptions() {
  octree::OctreeOptions o;
  o.set_resolution(0.02);
  return o;
}

// Random labelled points in a 2 m x 2 m x 0.5 m box (labels give map_state.pb its votes).
void AddPoints(octree::SemanticMap& map, std::mt19937_64& rng, size_t n, float x0) {
  octree::PointCloud cloud;
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (size_t i = 0; i < n; ++i) {
    cloud.points.emplace_back(x0 + 2.0f * u(rng), 2.0f * u(rng), 0.5f * u(rng));
    cloud.colours.push_back({static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng())});
    cloud.labels.push_back(static_cast<uint8_t>(rng() % 6));
  }
  cloud.origin = Eigen::Vector3d(x0 + 1.0, 1.0, 1.5);
  ASSERT_EQ(map.IntegratePointCloud(cloud), octree::FrameStatus::kIntegrated);
}

uint64_t RestoredDigest(const std::string& dir) { return octree::RestoreMapDirectory(dir)->ContentDigest(); }

TEST(DiskFullTest, OctreeSnapshotFailsCleanlyAndKeepsThePreviousOne) {
  SKIP_UNLESS_ROOT();
  std::mt19937_64 rng(12);
  octree::SemanticMap map(OctreeOptions());
  AddPoints(map, rng, 20000, 0.0f);
  const uint64_t first = map.ContentDigest();

  // The sizes of both versions' files, measured off the tmpfs.
  const std::string scratch = ::testing::TempDir() + "/disk_full_octree_sizes";
  fs::remove_all(scratch);
  map.SaveSnapshot(scratch);
  const uint64_t first_size = fs::file_size(scratch + "/octree.ot") + fs::file_size(scratch + "/map_state.pb");
  octree::SemanticMap bigger(OctreeOptions());
  {
    std::mt19937_64 same(12);
    AddPoints(bigger, same, 20000, 0.0f);
    AddPoints(bigger, same, 40000, 2.0f);  // a second box beside the first
  }
  const uint64_t second = bigger.ContentDigest();
  ASSERT_NE(first, second);
  bigger.SaveSnapshot(scratch);
  const uint64_t ot_size = fs::file_size(scratch + "/octree.ot");
  const uint64_t state_size = fs::file_size(scratch + "/map_state.pb");
  fs::remove_all(scratch);
  std::cout << "[ figures ] octree snapshot: first " << first_size << " bytes, second " << ot_size << " + "
            << state_size << " bytes (octree.ot + map_state.pb)\n";
  ASSERT_GT(state_size, 2 * 4096u) << "map_state.pb too small to fill the disk between the two files";

  Tmpfs disk("octree", PageUp(first_size) + PageUp(ot_size) + PageUp(state_size) + 64 * 1024);
  ASSERT_TRUE(disk.mounted()) << disk.error();
  const std::string dir = disk.path("snapshot");
  map.SaveSnapshot(dir);
  ASSERT_EQ(RestoredDigest(dir), first);
  const std::string first_digest_json = Digest("--octree", dir);
  ASSERT_NE(first_digest_json.find(Hex(first)), std::string::npos) << first_digest_json;

  // Free space left for the second snapshot [bytes], and the file that cannot be written:
  // none at all; half of octree.ot; octree.ot and a page of map_state.pb.
  const std::vector<std::pair<uint64_t, std::string>> cases = {
      {0, "octree.ot"}, {PageUp(ot_size / 2), "octree.ot"}, {PageUp(ot_size) + 4096, "map_state.pb"}};
  for (const auto& [leave, file] : cases) {
    SCOPED_TRACE("free " + std::to_string(leave) + " bytes");
    disk.Fill(leave);
    try {
      bigger.SaveSnapshot(dir);
      ADD_FAILURE() << "the snapshot was written on a full disk";
    } catch (const std::runtime_error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(dir + "/" + file + " not written"), std::string::npos) << message;
      EXPECT_NE(message.find(kNoSpace), std::string::npos) << message;
      EXPECT_NE(message.find("the previous file, if any, is kept"), std::string::npos) << message;
    }
    EXPECT_EQ(TempFiles(dir), std::vector<std::string>{});
    EXPECT_EQ(RestoredDigest(dir), first);  // the previous pair, not a mix
    disk.Unfill();
  }
  EXPECT_EQ(Digest("--octree", dir), first_digest_json);  // the tool reads the same map

  // With space again the new snapshot goes in.
  bigger.SaveSnapshot(dir);
  EXPECT_EQ(RestoredDigest(dir), second);
  EXPECT_EQ(TempFiles(dir), std::vector<std::string>{});
}

// No root needed: a child process saves two maps in turn into one directory and is killed
// with SIGKILL at random moments; the directory then restores to one of the two maps, never
// to a mix or not at all (once the first save has finished).
TEST(DiskFullTest, OctreeSnapshotKilledAtAnyMomentRestoresOneOfTheSavedMaps) {
  std::mt19937_64 rng(5);
  octree::SemanticMap a(OctreeOptions()), b(OctreeOptions());
  AddPoints(a, rng, 8000, 0.0f);
  AddPoints(b, rng, 8000, 0.0f);
  AddPoints(b, rng, 8000, 2.0f);
  const std::string dir = ::testing::TempDir() + "/disk_full_killed";
  fs::remove_all(dir);
  a.SaveSnapshot(dir);
  std::uniform_int_distribution<int> delay_us(0, 60000);
  std::map<uint64_t, int> restored;
  for (int round = 0; round < 25; ++round) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      log::SetLevel(log::Level::kWarn);
      try {
        for (int i = 0;; ++i) (i % 2 == 0 ? b : a).SaveSnapshot(dir);  // until killed
      } catch (...) {
        _exit(3);
      }
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    try {
      octree::SemanticMap m(OctreeOptions());
      m.RestoreSnapshot(dir);
      const uint64_t d = m.ContentDigest();
      EXPECT_TRUE(d == a.ContentDigest() || d == b.ContentDigest()) << "round " << round << ": a mixed map";
      ++restored[d];
    } catch (const std::exception& e) {
      ADD_FAILURE() << "round " << round << ": " << e.what();
    }
  }
  // The next save cleans up whatever the kill left.
  a.SaveSnapshot(dir);
  EXPECT_EQ(TempFiles(dir), std::vector<std::string>{});
  EXPECT_EQ(RestoredDigest(dir), a.ContentDigest());
  std::cout << "[ figures ] killed saves restored " << restored[a.ContentDigest()] << "x the first map, "
            << restored[b.ContentDigest()] << "x the second\n";
  fs::remove_all(dir);
}

// --- Grid snapshots -----------------------------------------------------------------------

grid::ElevationGridOptions GridOptions() {
  grid::ElevationGridOptions o;
  o.set_max_robot_height(0.45);
  return o;
}

// `tiles` tiles of random heights and labels at x = 0 .. tiles-1.
void AddTiles(grid::ElevationGrid& grid, std::mt19937_64& rng, int first, int tiles) {
  const double res = grid.resolution();
  const int size = grid.tile_size();
  std::uniform_real_distribution<float> h(-0.2f, 0.4f);
  for (int k = first; k < first + tiles; ++k) {
    grid::TileRaster t;
    t.key = {k, 1};
    t.version = 3;
    t.resolution = res;
    t.size_x = t.size_y = static_cast<uint32_t>(size);
    t.origin_x = t.key.x * size * res;
    t.origin_y = t.key.y * size * res;
    for (int i = 0; i < size * size; ++i) {
      t.heights.push_back(h(rng));
      t.labels.push_back(static_cast<uint8_t>(rng() % 8));
    }
    t.catalogue = "outdoor";
    ASSERT_EQ(grid.ApplyTile(t).status, grid::TileApplyStatus::kApplied);
  }
}

TEST(DiskFullTest, GridSnapshotFailsCleanlyAndKeepsThePreviousOne) {
  SKIP_UNLESS_ROOT();
  std::mt19937_64 rng(4);
  grid::ElevationGrid grid(GridOptions());
  AddTiles(grid, rng, 0, 4);
  const uint64_t first = grid.ContentDigest();
  Tmpfs disk("grid", 1024 * 1024);
  ASSERT_TRUE(disk.mounted()) << disk.error();
  const std::string path = disk.path("grid/grid_snapshot.pb");
  grid_server::WriteGridSnapshot(grid, path);
  const uint64_t first_size = fs::file_size(path);
  const std::string first_digest_json = Digest("--grid", path);
  ASSERT_NE(first_digest_json.find(Hex(first)), std::string::npos) << first_digest_json;

  AddTiles(grid, rng, 4, 4);  // twice the tiles: the new file needs about twice the space
  const uint64_t second = grid.ContentDigest();
  for (const uint64_t leave : {uint64_t{0}, PageUp(first_size)}) {
    SCOPED_TRACE("free " + std::to_string(leave) + " bytes");
    disk.Fill(leave);
    try {
      grid_server::WriteGridSnapshot(grid, path);
      ADD_FAILURE() << "the snapshot was written on a full disk";
    } catch (const std::runtime_error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path + " not written (" + path + ".tmp: write failed at byte"), std::string::npos)
          << message;
      EXPECT_NE(message.find(kNoSpace), std::string::npos) << message;
    }
    EXPECT_EQ(TempFiles(disk.path("grid")), std::vector<std::string>{});
    grid::ElevationGrid restored(GridOptions());
    EXPECT_EQ(grid_server::RestoreGridSnapshot(restored, path), 4u);
    EXPECT_EQ(restored.ContentDigest(), first);
    disk.Unfill();
  }
  EXPECT_EQ(Digest("--grid", path), first_digest_json);
  grid_server::WriteGridSnapshot(grid, path);
  grid::ElevationGrid restored(GridOptions());
  EXPECT_EQ(grid_server::RestoreGridSnapshot(restored, path), 8u);
  EXPECT_EQ(restored.ContentDigest(), second);
}

// --- terrain-recorder ---------------------------------------------------------------------

TEST(DiskFullTest, RecorderStopsWithAClearErrorAndKeepsAReadableFile) {
  SKIP_UNLESS_ROOT();
  constexpr int kMessages = 300;
  constexpr int kBytes = 4096;  // payload of each frame [bytes]: 1.2 MB in all
  Tmpfs disk("recorder", 256 * 1024);
  ASSERT_TRUE(disk.mounted()) << disk.error();
  const std::string path = disk.path("run.mcap");
  const std::string domain = std::to_string(testing::TestDomain());

  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant participant(options);
  std::mutex mutex;
  std::optional<msg::system::Heartbeat> heartbeat;
  transport::Subscriber<msg::system::Heartbeat> heartbeats(
      participant, transport::topics::kHeartbeat, [&](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
        if (h.service() != "terrain-recorder") return;
        std::lock_guard<std::mutex> lock(mutex);
        heartbeat = h;
      });

  const auto start = std::chrono::steady_clock::now();
  ChildProcess recorder({testing::BinDir() + "/terrain-recorder", "record", "--out", path, "--domain", domain,
                         "--topics", "terrain/frames", "--qos-map", "sensor_stream=sensor_stream_reliable",
                         "--compression", "none", "--chunk-size", "0.02"});
  ASSERT_TRUE(recorder.WaitForOutput("RECORDING", 30s)) << recorder.ErrorOutput();
  ChildProcess peer({testing::BinDir() + "/../tests/terrain-recorder-peer", "flood", "--domain", domain, "--count",
                     std::to_string(kMessages), "--bytes", std::to_string(kBytes)});
  ASSERT_TRUE(peer.WaitForOutput("DONE", 120s)) << peer.Output() << peer.ErrorOutput();

  // The error is logged at ERROR with the file and the OS error, and is in the heartbeat.
  EXPECT_TRUE(recorder.WaitForErrorOutput("ERROR [recorder] recording stopped: " + path + ": ", 20s))
      << recorder.ErrorOutput();
  EXPECT_NE(recorder.ErrorOutput().find(kNoSpace), std::string::npos) << recorder.ErrorOutput();
  bool reported = false;
  for (auto deadline = std::chrono::steady_clock::now() + 20s; !reported && std::chrono::steady_clock::now() < deadline;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      reported = heartbeat && heartbeat->state() == msg::system::SERVICE_FAILED &&
                 heartbeat->last_error().find(kNoSpace) != std::string::npos &&
                 heartbeat->last_error().find(path) != std::string::npos;
    }
    if (!reported) std::this_thread::sleep_for(100ms);
  }
  EXPECT_TRUE(reported) << (heartbeat ? heartbeat->last_error() : std::string("no heartbeat"));
  EXPECT_TRUE(recorder.Running());  // no crash; it stays up (FAILED) until stopped

  recorder.Signal(SIGINT);
  EXPECT_EQ(recorder.Wait(30s), 1) << recorder.Output() << recorder.ErrorOutput();  // data lost: exit 1
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string out = recorder.Output(), err = recorder.ErrorOutput();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("recorded (\\d+) messages"))) << out;
  const int written = std::stoi(m[1]);
  ASSERT_TRUE(std::regex_search(err, m, std::regex("(\\d+) message\\(s\\) lost to the write error"))) << err;
  const int lost = std::stoi(m[1]);
  // "PATH: no room for N bytes at byte B: No space left on device" (the space for the next chunk
  // and the summary could not be reserved) or "PATH: write failed at byte B: ...".
  EXPECT_TRUE(std::regex_search(err, std::regex("error: " + path + ": (no room for \\d+ bytes|write failed) at byte \\d+: " +
                                                kNoSpace)))
      << err;
  EXPECT_NE(err.find(path + " was finished after its last complete chunk (" + std::to_string(written) +
                     " messages, readable)"),
            std::string::npos)
      << err;
  EXPECT_GT(written, 10);
  EXPECT_GT(lost, 0);
  EXPECT_EQ(written + lost, kMessages) << out << err;  // reliable: every frame reached the recorder
  for (const char* marker : {"ERROR [recorder]", "terrain-recorder record:"}) {  // what the user reads
    for (auto at = err.find(marker); at != std::string::npos; at = err.find(marker, at + 1)) {
      std::cout << "[ message ] " << err.substr(at, err.find('\n', at) - at) << "\n";
    }
  }
  std::cout << "[ figures ] recorder on a 256 KiB tmpfs: " << written << " of " << kMessages
            << " frames in the file, " << lost << " lost, " << seconds << " s\n";

  // The file holds exactly the first `written` frames, as a complete, valid MCAP file.
  mcap::Reader reader(path);
  const mcap::ValidationReport report = reader.Validate();
  EXPECT_TRUE(report.data_crc_checked);
  EXPECT_TRUE(report.summary_crc_checked);
  EXPECT_EQ(report.messages, static_cast<uint64_t>(written));
  uint64_t expected = 0;
  reader.ReadMessages([&](const mcap::Channel& c, const mcap::MessageView& msg) {
    EXPECT_EQ(c.topic, "terrain/frames");
    transport::DdsType<msg::sensor::RgbdFrame>::PubSubType type;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(msg.size));
    std::memcpy(payload.data, msg.data, msg.size);
    payload.length = static_cast<uint32_t>(msg.size);
    msg::sensor::RgbdFrame frame;
    EXPECT_TRUE(type.deserialize(&payload, &frame));
    EXPECT_EQ(frame.header().sequence_number(), expected);
    ++expected;
    return true;
  });
  EXPECT_EQ(expected, static_cast<uint64_t>(written));
  std::string info_out, info_err;
  EXPECT_EQ(testing::RunCommand({testing::BinDir() + "/terrain-recorder", "info", path}, &info_out, &info_err), 0)
      << info_err;
  EXPECT_NE(info_out.find(std::to_string(written)), std::string::npos) << info_out;
  peer.CloseStdin();
}

}  // namespace
}  // namespace terrain
