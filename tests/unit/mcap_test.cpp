// terrain_mcap: write -> read round trips, CRC checks, recovery of truncated files, errors.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "terrain/mcap/idl_schema.h"
#include "terrain/mcap/reader.h"
#include "terrain/mcap/writer.h"

namespace terrain {
namespace mcap {
namespace {

struct Written {
  uint16_t channel;
  uint32_t sequence;
  Timestamp log_time;
  Timestamp publish_time;
  std::vector<uint8_t> data;
};

std::string TempPath(const std::string& name) {
  return "/tmp/terrain_mcap_test_" + std::to_string(getpid()) + "_" + name + ".mcap";
}

std::vector<uint8_t> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteFile(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// Writes `count` seeded random messages on three channels; returns them in write order.
std::vector<Written> WriteSample(const std::string& path, WriterOptions options, size_t count,
                                 uint64_t seed, Summary* summary = nullptr) {
  std::mt19937_64 rng(seed);
  Writer writer(path, options);
  const uint16_t s1 = writer.AddSchema("terrain::msg::slam::CameraPose", kOmgIdlEncoding,
                                       OmgIdlSchemaFor("terrain::msg::slam::CameraPose"));
  const uint16_t s2 = writer.AddSchema("terrain::msg::grid::GridTile", kOmgIdlEncoding,
                                       OmgIdlSchemaFor("terrain::msg::grid::GridTile"));
  std::vector<uint16_t> channels = {
      writer.AddChannel(s1, "terrain/camera_pose", kCdrEncoding, {{"qos_profile", "pose_stream"}}),
      writer.AddChannel(s2, "terrain/grid_tiles", kCdrEncoding, {{"qos_profile", "map_state"}, {"keyed", "true"}}),
      writer.AddChannel(0, "raw/no_schema", "", {})};
  std::vector<Written> written;
  Timestamp t = 1700000000000000000ULL;
  std::uniform_int_distribution<size_t> size(0, 3000);
  for (size_t i = 0; i < count; ++i) {
    Written w;
    w.channel = channels[rng() % channels.size()];
    w.sequence = static_cast<uint32_t>(i);
    t += rng() % 5000000;
    w.log_time = t;
    w.publish_time = t - rng() % 1000;
    w.data.resize(size(rng));
    for (auto& b : w.data) b = static_cast<uint8_t>(rng() % 7);  // compressible
    writer.Write({w.channel, w.sequence, w.log_time, w.publish_time, w.data.data(), w.data.size()});
    written.push_back(std::move(w));
  }
  if (summary != nullptr) *summary = writer.summary();
  writer.Close();
  return written;
}

std::vector<Written> ReadAll(const std::string& path) {
  Reader reader(path);
  std::vector<Written> read;
  reader.ReadMessages([&](const Channel& c, const MessageView& m) {
    read.push_back({c.id, m.sequence, m.log_time, m.publish_time,
                    std::vector<uint8_t>(m.data, m.data + m.size)});
    return true;
  });
  return read;
}

void ExpectSamePrefix(const std::vector<Written>& written, const std::vector<Written>& read) {
  ASSERT_LE(read.size(), written.size());
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].channel, written[i].channel) << i;
    EXPECT_EQ(read[i].sequence, written[i].sequence) << i;
    EXPECT_EQ(read[i].log_time, written[i].log_time) << i;
    EXPECT_EQ(read[i].publish_time, written[i].publish_time) << i;
    ASSERT_EQ(read[i].data, written[i].data) << i;
  }
}

class McapRoundTrip : public ::testing::TestWithParam<Compression> {};

TEST_P(McapRoundTrip, EveryMessageComesBackAndEveryCrcChecks) {
  const std::string path = TempPath(std::string("roundtrip_") + CompressionName(GetParam()));
  WriterOptions options;
  options.compression = GetParam();
  options.chunk_size = 16 * 1024;
  const auto written = WriteSample(path, options, 600, 42);
  const auto read = ReadAll(path);
  ASSERT_EQ(read.size(), written.size());
  ExpectSamePrefix(written, read);

  Reader reader(path);
  EXPECT_EQ(reader.header().library, "terrain-mcap 0.1");
  const Summary& summary = reader.summary();
  ASSERT_EQ(summary.schemas.size(), 2u);
  ASSERT_EQ(summary.channels.size(), 3u);
  EXPECT_EQ(summary.schemas.at(1).name, "terrain::msg::slam::CameraPose");
  EXPECT_EQ(summary.schemas.at(1).encoding, "omgidl");
  EXPECT_EQ(summary.channels.at(2).metadata.at("qos_profile"), "map_state");
  EXPECT_EQ(summary.channels.at(2).message_encoding, "cdr");
  EXPECT_GT(summary.chunk_indexes.size(), 10u);
  for (const auto& index : summary.chunk_indexes) EXPECT_EQ(index.compression, CompressionName(GetParam()));
  ASSERT_TRUE(summary.statistics.has_value());
  EXPECT_EQ(summary.statistics->message_count, written.size());
  EXPECT_EQ(summary.statistics->chunk_count, summary.chunk_indexes.size());
  EXPECT_EQ(summary.statistics->message_start_time, written.front().log_time);
  EXPECT_EQ(summary.statistics->message_end_time, written.back().log_time);
  uint64_t per_channel = 0;
  for (const auto& [id, n] : summary.statistics->channel_message_counts) per_channel += n;
  EXPECT_EQ(per_channel, written.size());

  const ValidationReport report = reader.Validate();
  EXPECT_EQ(report.messages, written.size());
  EXPECT_EQ(report.chunks, summary.chunk_indexes.size());
  EXPECT_GE(report.message_indexes, report.chunks);
  EXPECT_TRUE(report.data_crc_checked);
  EXPECT_TRUE(report.summary_crc_checked);

  // Seeking by time with the chunk indexes gives exactly the messages from that time on.
  const Timestamp start = written[written.size() / 2].log_time;
  std::vector<uint32_t> sequences;
  ReadOptions from_middle;
  from_middle.start_time = start;
  reader.ReadMessages([&](const Channel&, const MessageView& m) {
    sequences.push_back(m.sequence);
    return true;
  }, from_middle);
  std::vector<uint32_t> expected;
  for (const auto& w : written) {
    if (w.log_time >= start) expected.push_back(w.sequence);
  }
  EXPECT_EQ(sequences, expected);

  // Topic filter.
  ReadOptions only_tiles;
  only_tiles.topics = {"terrain/grid_tiles"};
  const uint64_t tiles = reader.ReadMessages([](const Channel& c, const MessageView&) {
    EXPECT_EQ(c.topic, "terrain/grid_tiles");
    return true;
  }, only_tiles);
  EXPECT_EQ(tiles, summary.statistics->channel_message_counts.at(2));
  std::remove(path.c_str());
}

INSTANTIATE_TEST_SUITE_P(Compressions, McapRoundTrip,
                         ::testing::Values(Compression::kNone, Compression::kZstd, Compression::kLz4),
                         [](const auto& info) {
                           return std::string(info.param == Compression::kNone ? "none" : CompressionName(info.param));
                         });

TEST(McapTest, EmptyFileWithoutMessagesIsValid) {
  const std::string path = TempPath("empty");
  { Writer writer(path); }
  Reader reader(path);
  EXPECT_EQ(reader.Validate().messages, 0u);
  EXPECT_EQ(reader.ComputeStatistics().message_count, 0u);
  std::remove(path.c_str());
}

TEST(McapTest, TruncatedAtRandomOffsetsIsRecoveredUpToTheLastCompleteChunk) {
  const std::string path = TempPath("truncate_src");
  WriterOptions options;
  options.chunk_size = 8 * 1024;
  options.compression = Compression::kZstd;
  const auto written = WriteSample(path, options, 400, 7);
  const std::vector<uint8_t> original = ReadFile(path);
  const Summary summary = Reader(path).summary();
  ASSERT_GT(summary.chunk_indexes.size(), 5u);
  const uint64_t data_end = summary.chunk_indexes.back().chunk_start_offset +
                            summary.chunk_indexes.back().chunk_length +
                            summary.chunk_indexes.back().message_index_length;

  std::mt19937_64 rng(20240601);
  std::vector<uint64_t> cuts = {0, 7, 8, 20, data_end, data_end + 5, original.size() - 1};
  for (const auto& index : summary.chunk_indexes) {  // exactly at and just inside chunk boundaries
    cuts.push_back(index.chunk_start_offset);
    cuts.push_back(index.chunk_start_offset + index.chunk_length);
    cuts.push_back(index.chunk_start_offset + index.chunk_length + 3);
  }
  for (int i = 0; i < 40; ++i) cuts.push_back(rng() % original.size());

  const std::string cut_path = TempPath("truncated");
  for (const uint64_t cut : cuts) {
    SCOPED_TRACE("cut at " + std::to_string(cut) + " of " + std::to_string(original.size()));
    WriteFile(cut_path, std::vector<uint8_t>(original.begin(), original.begin() + static_cast<long>(cut)));
    // Reading a truncated file is a clear error, never a crash.
    try {
      Reader reader(cut_path);
      reader.Validate();
      FAIL() << "a truncated file passed validation";
    } catch (const McapError& e) {
      const std::string what = e.what();
      EXPECT_TRUE(what.find("truncated") != std::string::npos ||
                  what.find("not an MCAP file") != std::string::npos ||
                  what.find("CRC mismatch") != std::string::npos) << what;
    }
    const uint64_t header_end = 8 + 9 + 4 + 4 + std::string("terrain-mcap 0.1").size();
    if (cut < header_end) {  // not even a complete header: nothing to recover
      EXPECT_THROW(Recover(cut_path), McapError);
      continue;
    }
    const RecoveryReport report = Recover(cut_path);
    EXPECT_FALSE(report.was_complete);
    // Every chunk whose record is complete in the cut file is kept.
    size_t chunks = 0;
    uint64_t messages = 0;
    {
      // Messages per chunk from the original's chunk indexes.
      Reader original_reader(path);
      for (const auto& index : original_reader.summary().chunk_indexes) {
        if (index.chunk_start_offset + index.chunk_length > std::min(cut, data_end)) break;
        ++chunks;
      }
      uint64_t seen = 0;
      original_reader.ReadMessages([&](const Channel&, const MessageView& m) {
        size_t chunk_number = 0;
        for (const auto& index : original_reader.summary().chunk_indexes) {
          if (index.chunk_start_offset == m.chunk_offset) break;
          ++chunk_number;
        }
        if (chunk_number < chunks) ++messages;
        ++seen;
        return true;
      });
    }
    EXPECT_EQ(report.chunks, chunks);
    EXPECT_EQ(report.messages, messages);
    Reader recovered(cut_path);
    const ValidationReport check = recovered.Validate();
    EXPECT_EQ(check.chunks, chunks);
    EXPECT_EQ(check.messages, messages);
    EXPECT_TRUE(check.data_crc_checked);
    EXPECT_TRUE(check.summary_crc_checked);
    if (chunks > 0) {  // every schema and channel was written before the first chunk
      EXPECT_EQ(recovered.summary().schemas.size(), 2u);
      EXPECT_EQ(recovered.summary().channels.size(), 3u);
    }
    const auto read = ReadAll(cut_path);
    EXPECT_EQ(read.size(), messages);
    ExpectSamePrefix(written, read);
    // Recovering again changes nothing.
    EXPECT_TRUE(Recover(cut_path).was_complete);
  }
  std::remove(path.c_str());
  std::remove(cut_path.c_str());
}

TEST(McapTest, CompleteFileIsLeftAloneByRecover) {
  const std::string path = TempPath("complete");
  WriteSample(path, {}, 50, 3);
  const auto before = ReadFile(path);
  const RecoveryReport report = Recover(path);
  EXPECT_TRUE(report.was_complete);
  EXPECT_EQ(report.messages, 50u);
  EXPECT_EQ(ReadFile(path), before);
  std::remove(path.c_str());
}

TEST(McapTest, CorruptedChunkDataNamesTheCrcMismatchAndTheChunk) {
  const std::string path = TempPath("corrupt_chunk");
  WriterOptions options;
  options.chunk_size = 8 * 1024;
  Summary summary;
  WriteSample(path, options, 200, 11, &summary);
  auto bytes = ReadFile(path);
  const ChunkIndex& third = summary.chunk_indexes.at(2);
  // A byte inside the (uncompressed) records of the third chunk.
  bytes[third.chunk_start_offset + third.chunk_length - 100] ^= 0x5a;
  WriteFile(path, bytes);
  Reader reader(path);  // footer and summary are intact
  const std::string where = "Chunk record at offset " + std::to_string(third.chunk_start_offset);
  try {
    reader.Validate();
    FAIL() << "corruption not detected";
  } catch (const McapError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(where + ": CRC mismatch of the uncompressed records (stored 0x"), std::string::npos) << what;
    EXPECT_NE(what.find(path), std::string::npos) << what;
  }
  EXPECT_THROW(reader.ReadMessages([](const Channel&, const MessageView&) { return true; }), McapError);
  // Recovery keeps the two intact chunks before it.
  const RecoveryReport report = Recover(path);
  EXPECT_EQ(report.chunks, 2u);
  EXPECT_NE(report.stop_reason.find("CRC mismatch"), std::string::npos) << report.stop_reason;
  EXPECT_NO_THROW(Reader(path).Validate());
  std::remove(path.c_str());
}

TEST(McapTest, CorruptedCompressedChunkIsAClearError) {
  const std::string path = TempPath("corrupt_zstd");
  WriterOptions options;
  options.chunk_size = 8 * 1024;
  options.compression = Compression::kZstd;
  Summary summary;
  WriteSample(path, options, 200, 12, &summary);
  auto bytes = ReadFile(path);
  const ChunkIndex& first = summary.chunk_indexes.at(0);
  bytes[first.chunk_start_offset + first.chunk_length - 40] ^= 0xff;
  WriteFile(path, bytes);
  try {
    Reader(path).Validate();
    FAIL();
  } catch (const McapError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("Chunk record at offset " + std::to_string(first.chunk_start_offset)), std::string::npos) << what;
    EXPECT_TRUE(what.find("CRC mismatch") != std::string::npos || what.find("zstd") != std::string::npos) << what;
  }
  std::remove(path.c_str());
}

// Peak resident memory of this process so far [bytes].
uint64_t PeakRssBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<uint64_t>(usage.ru_maxrss) * 1024;
}

// Fuzz finding (CI, libFuzzer out-of-memory): a chunk header whose uncompressed size claims
// gigabytes made the reader allocate (and zero) that much before it found the compression name
// unknown or the data short. Every claim is now checked before allocating, and decompressed
// data goes into a buffer that grows with the real output.
TEST(McapTest, ChunkSizeClaimsTakeNoMemory) {
  const std::string path = TempPath("size_claim");
  WriterOptions options;
  options.chunk_size = 1 << 20;  // one chunk
  options.compression = Compression::kZstd;
  WriteSample(path, options, 50, 21);
  const Summary summary = Reader(path).summary();
  ASSERT_EQ(summary.chunk_indexes.size(), 1u);
  const uint64_t chunk = summary.chunk_indexes[0].chunk_start_offset;
  const uint64_t real_size = summary.chunk_indexes[0].uncompressed_size;
  const std::vector<uint8_t> original = ReadFile(path);
  // Chunk record: opcode (1), length (8), start and end time (2 x 8), uncompressed size (8),
  // uncompressed CRC (4), compression (4-byte length + name).
  const size_t size_field = chunk + 25;
  const size_t name_field = chunk + 41;
  ASSERT_EQ(std::string(original.begin() + name_field, original.begin() + name_field + 4), "zstd");
  const auto read_error = [&](uint64_t claimed_size, const std::string& name) {
    std::vector<uint8_t> bytes = original;
    std::memcpy(bytes.data() + size_field, &claimed_size, 8);
    std::memcpy(bytes.data() + name_field, name.data(), 4);
    WriteFile(path, bytes);
    try {
      Reader(path).ReadMessages([](const Channel&, const MessageView&) { return true; });
    } catch (const McapError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const uint64_t three_gib = 3ull << 30;
  const uint64_t rss_before = PeakRssBytes();
  const std::string unknown = read_error(three_gib, "zstx");
  EXPECT_NE(unknown.find("Chunk record at offset " + std::to_string(chunk) + ": unsupported chunk compression 'zstx'"),
            std::string::npos) << unknown;
  const std::string claimed = read_error(three_gib, "zstd");
  EXPECT_NE(claimed.find("zstd data decompressed to " + std::to_string(real_size) +
                         " bytes (frame complete), the chunk header says " + std::to_string(three_gib)),
            std::string::npos) << claimed;
  const std::string beyond = read_error(uint64_t{5} << 30, "zstd");
  EXPECT_NE(beyond.find("uncompressed size 5368709120 is impossible"), std::string::npos) << beyond;
  EXPECT_LT(PeakRssBytes() - rss_before, uint64_t{256} << 20) << "the claims took memory";
  // Data longer than its header says is noticed too, as is data shorter.
  const std::string longer = read_error(real_size - 1, "zstd");
  EXPECT_NE(longer.find("decompressed to more than " + std::to_string(real_size - 1) + " bytes"), std::string::npos) << longer;
  EXPECT_NE(read_error(real_size + 1, "zstd").find("decompressed to " + std::to_string(real_size) + " bytes"), std::string::npos);
  EXPECT_EQ(read_error(real_size, "zstd"), "no error");
  std::remove(path.c_str());
}

TEST(McapTest, CorruptedSummaryAndDataSectionNameTheirCrcs) {
  const std::string path = TempPath("corrupt_summary");
  WriteSample(path, {}, 100, 13);
  const auto original = ReadFile(path);
  // A byte in the summary (just before the summary offsets and the footer).
  auto bytes = original;
  bytes[bytes.size() - 8 - 29 - 3 * 26 - 5] ^= 1;
  WriteFile(path, bytes);
  try {
    Reader reader(path);
    FAIL();
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("Footer record at offset"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("summary CRC mismatch (stored 0x"), std::string::npos) << e.what();
  }
  // A byte of a Schema record's text in the data section (outside chunks): the data CRC.
  bytes = original;
  bytes[100] ^= 0x20;
  WriteFile(path, bytes);
  try {
    Reader(path).Validate();
    FAIL();
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("Data End record at offset"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("data-section CRC mismatch"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

TEST(McapTest, RandomByteFlipsNeverCrashTheReader) {
  const std::string path = TempPath("flips_src");
  WriterOptions options;
  options.chunk_size = 4096;
  options.compression = Compression::kLz4;
  WriteSample(path, options, 100, 14);
  const auto original = ReadFile(path);
  std::mt19937_64 rng(99);
  const std::string flipped = TempPath("flipped");
  int detected = 0;
  for (int i = 0; i < 200; ++i) {
    auto bytes = original;
    const size_t at = rng() % bytes.size();
    bytes[at] ^= static_cast<uint8_t>(1 + rng() % 255);
    WriteFile(flipped, bytes);
    try {
      Reader reader(flipped);
      reader.Validate();
      reader.ReadMessages([](const Channel&, const MessageView&) { return true; });
    } catch (const McapError&) {
      ++detected;
    }
  }
  // Every flip lands in a CRC-protected byte except the Header (before the data CRC starts...
  // it is covered too) and the footer CRC field itself: nearly all are detected.
  EXPECT_GE(detected, 195);
  std::remove(path.c_str());
  std::remove(flipped.c_str());
}

TEST(McapTest, NonMcapFilesAreClearErrors) {
  const std::string path = TempPath("not_mcap");
  WriteFile(path, std::vector<uint8_t>{'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '\n'});
  try {
    Reader reader(path);
    FAIL();
  } catch (const McapError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": not an MCAP file (the first 8 bytes are not the MCAP magic 89 4d 43 41 50 30 0d 0a)");
  }
  EXPECT_THROW(Recover(path), McapError);
  WriteFile(path, {});
  EXPECT_THROW(Reader{path}, McapError);
  try {
    Reader reader("/nonexistent/x.mcap");
    FAIL();
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.mcap: cannot open"), std::string::npos);
  }
  EXPECT_THROW(Reader{"/tmp"}, McapError);
  std::remove(path.c_str());
}

// Fuzz finding: Recover accepted a Header record the Reader cannot decode and "repaired" a
// file that still did not open; such a file has nothing to recover.
TEST(McapTest, MalformedHeaderIsNotRecovered) {
  const std::string path = TempPath("bad_header");
  std::vector<uint8_t> bytes(std::begin(kMagic), std::end(kMagic));
  const std::vector<uint8_t> header = {0x01, 8, 0, 0, 0, 0, 0, 0, 0,  // Header, 8 bytes
                                       0xe8, 0x03, 0, 0, 'a', 'b', 'c', 'd'};  // profile of 1000 bytes?
  bytes.insert(bytes.end(), header.begin(), header.end());
  WriteFile(path, bytes);
  EXPECT_THROW(Reader{path}, McapError);
  try {
    Recover(path);
    FAIL() << "recovered a file with a malformed Header";
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing to recover"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

// The inputs of the mcap_fuzzer findings (tests/fuzz/README.md): Recover either refuses a
// file or leaves one that opens, reads and validates (a schema redefined differently, chunk
// times that disagree with the messages and a malformed Header were "recovered" into files
// the Reader rejected).
TEST(McapTest, FuzzFindingsRecoverIntoReadableFilesOrNotAtAll) {
  const char* source = std::getenv("TERRAIN_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::filesystem::path dir = std::filesystem::path(source) / "tests/fuzz/corpus/mcap_fuzzer";
  int findings = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().filename().string().rfind("finding-", 0) != 0) continue;
    ++findings;
    const std::string path = TempPath("finding");
    std::filesystem::copy_file(entry.path(), path, std::filesystem::copy_options::overwrite_existing);
    bool recovered = false;
    try {
      (void)Recover(path);
      recovered = true;
    } catch (const McapError&) {
    }
    if (recovered) {
      try {
        Reader reader(path);
        reader.ReadMessages([](const Channel&, const MessageView&) { return true; });
        (void)reader.Validate();
      } catch (const McapError& e) {
        ADD_FAILURE() << entry.path() << " recovered into an unreadable file: " << e.what();
      }
    }
    std::remove(path.c_str());
  }
  EXPECT_GE(findings, 3);
}

// A write error (here EFBIG from a file-size limit, as ENOSPC from a full disk) cuts the file
// back to its last complete chunk and fails the writer; Close() finishes the file there, or,
// when not even the summary fits, leaves a file that Recover() makes readable.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    rlimit limit = old_;
    limit.rlim_cur = bytes;
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    sigemptyset(&ignore.sa_mask);
    sigaction(SIGXFSZ, &ignore, &old_action_);  // EFBIG instead of the signal
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    sigaction(SIGXFSZ, &old_action_, nullptr);
  }

 private:
  rlimit old_{};
  struct sigaction old_action_ {};
};

struct LimitedRun {
  size_t accepted = 0;          // Write() calls that returned
  size_t in_complete_chunks = 0;  // of those, in chunks written before the error
  std::string write_error;
  std::string close_error;
};

// Writes 1000-byte messages in 8 KiB chunks until a write fails or `count` are written.
// `chunk_ends` (when given) receives the file size after each chunk [bytes].
LimitedRun WriteUntilFailure(const std::string& path, size_t count, std::vector<uint64_t>* chunk_ends) {
  WriterOptions options;
  options.chunk_size = 8192;
  LimitedRun run;
  Writer writer(path, options);
  const uint16_t channel = writer.AddChannel(0, "raw/bytes", "", {});
  std::vector<uint8_t> payload(1000);
  for (size_t i = 0; i < count; ++i) {
    payload[0] = static_cast<uint8_t>(i);
    try {
      writer.Write({channel, static_cast<uint32_t>(i), 1000 + i, 1000 + i, payload.data(), payload.size()});
    } catch (const McapError& e) {
      run.write_error = e.what();
      break;
    }
    ++run.accepted;
    if (writer.open_chunk_bytes() == 0) {
      run.in_complete_chunks = run.accepted;
      if (chunk_ends != nullptr) chunk_ends->push_back(writer.file_size());
    }
  }
  if (!run.write_error.empty()) {
    EXPECT_TRUE(writer.failed());
    EXPECT_EQ(writer.statistics().message_count, run.in_complete_chunks);
    uint8_t byte = 1;
    try {
      writer.Write({channel, 0, 0, 0, &byte, 1});
      ADD_FAILURE() << "a failed writer accepted a message";
    } catch (const McapError& e) {
      EXPECT_NE(std::string(e.what()).find("after a write error"), std::string::npos) << e.what();
    }
  }
  try {
    writer.Close();
  } catch (const McapError& e) {
    run.close_error = e.what();
  }
  return run;
}

TEST(McapTest, WriteErrorKeepsEveryCompleteChunkInAFinishedFile) {
  const std::string path = TempPath("write_error");
  std::vector<uint64_t> chunk_ends;
  const LimitedRun free_run = WriteUntilFailure(path, 80, &chunk_ends);
  ASSERT_TRUE(free_run.write_error.empty()) << free_run.write_error;
  ASSERT_GE(chunk_ends.size(), 6u);
  {
    // Room for four chunks and half of the fifth: the summary fits into the half.
    FileSizeLimit limit(chunk_ends[3] + 4096);
    const LimitedRun run = WriteUntilFailure(path, 80, nullptr);
    EXPECT_NE(run.write_error.find(path + ": write failed at byte"), std::string::npos) << run.write_error;
    EXPECT_NE(run.write_error.find(std::strerror(EFBIG)), std::string::npos) << run.write_error;
    EXPECT_EQ(run.close_error, "");
    EXPECT_GT(run.accepted, run.in_complete_chunks);  // the chunk being written was lost
    Reader reader(path);
    const ValidationReport report = reader.Validate();
    EXPECT_TRUE(report.data_crc_checked);
    EXPECT_TRUE(report.summary_crc_checked);
    EXPECT_EQ(report.messages, run.in_complete_chunks);
    EXPECT_EQ(reader.summary().chunk_indexes.size(), 4u);
    EXPECT_EQ(ReadAll(path).size(), run.in_complete_chunks);
    EXPECT_EQ(run.in_complete_chunks, 4 * free_run.in_complete_chunks / chunk_ends.size());
  }
  LimitedRun run;
  {
    // Room for four chunks and 20 bytes: not even the summary fits; Recover() restores them.
    FileSizeLimit limit(chunk_ends[3] + 20);
    run = WriteUntilFailure(path, 80, nullptr);
  }
  EXPECT_NE(run.write_error.find(std::strerror(EFBIG)), std::string::npos) << run.write_error;
  EXPECT_NE(run.close_error.find("the file could not be finished"), std::string::npos) << run.close_error;
  EXPECT_NE(run.close_error.find("terrain-recorder recover " + path), std::string::npos) << run.close_error;
  EXPECT_EQ(std::filesystem::file_size(path), chunk_ends[3]);  // cut after the last complete chunk
  EXPECT_THROW(Reader{path}, McapError);  // no footer
  const RecoveryReport recovered = Recover(path);
  EXPECT_FALSE(recovered.was_complete);
  EXPECT_EQ(recovered.messages, run.in_complete_chunks);
  Reader reader(path);
  EXPECT_EQ(reader.Validate().messages, run.in_complete_chunks);
  EXPECT_EQ(reader.summary().chunk_indexes.size(), 4u);
  std::remove(path.c_str());
}

TEST(McapTest, WriterRejectsUnknownChannelsAndSchemas) {
  const std::string path = TempPath("writer_errors");
  Writer writer(path);
  EXPECT_THROW(writer.AddChannel(7, "t", "cdr", {}), McapError);
  uint8_t byte = 1;
  EXPECT_THROW(writer.Write({3, 0, 0, 0, &byte, 1}), McapError);
  writer.Close();
  EXPECT_THROW(writer.Write({1, 0, 0, 0, &byte, 1}), McapError);
  EXPECT_THROW(Writer("/nonexistent/dir/x.mcap"), McapError);
  EXPECT_THROW(ParseCompression("gzip"), std::invalid_argument);
  std::remove(path.c_str());
}

TEST(McapTest, SchemasAreSelfContainedIdlOfOurTypes) {
  EXPECT_EQ(EmbeddedIdlFiles().size(), 7u);
  const std::string frame = OmgIdlSchemaFor("terrain::msg::sensor::RgbdFrame");
  EXPECT_EQ(frame.find("#include"), std::string::npos);
  EXPECT_NE(frame.find("struct Header"), std::string::npos);      // from terrain_common.idl
  EXPECT_NE(frame.find("struct RgbdFrame"), std::string::npos);
  EXPECT_LT(frame.find("module common"), frame.find("module sensor"));  // dependencies first
  const std::string tile = OmgIdlSchemaFor("::terrain::msg::grid::GridTile");
  EXPECT_NE(tile.find("@key TileKey key;"), std::string::npos);
  EXPECT_EQ(OmgIdlSchemaFor("terrain::msg::plan::PlanStatus"), OmgIdlSchemaFor("terrain::msg::plan::PlanResult"));
  EXPECT_THROW(OmgIdlSchemaFor("terrain::sensor::NoSuchType"), std::invalid_argument);
  EXPECT_THROW(OmgIdlSchemaFor("Unscoped"), std::invalid_argument);
}

}  // namespace
}  // namespace mcap
}  // namespace terrain
