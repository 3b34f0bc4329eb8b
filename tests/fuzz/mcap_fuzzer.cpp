// Fuzz target: the MCAP reader and recovery (common/mcap: Reader, Validate, ReadMessages,
// ComputeStatistics, Recover), i.e. what `terrain-recorder info | replay | recover` does with a
// file from elsewhere. reader.h promises that nothing in a file makes the reader crash.
// Input: the bytes of an MCAP file.
// Checked: every failure is a McapError; a file that Recover() repaired (or found complete)
// opens, validates and reads without error afterwards.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "fuzz_support.h"
#include "terrain/mcap/reader.h"

namespace mcap = terrain::mcap;

namespace {

// Everything a reader of the file can do; returns the messages read.
uint64_t ReadAll(const std::string& path) {
  mcap::Reader reader(path);
  (void)reader.ComputeStatistics();
  uint64_t bytes = 0;
  const uint64_t messages = reader.ReadMessages([&](const mcap::Channel&, const mcap::MessageView& m) {
    if (m.size > 0 && m.data == nullptr) __builtin_trap();
    if (m.size > 0) bytes += m.data[0] + m.data[m.size - 1];  // touch both ends
    return true;
  });
  (void)reader.Validate();
  (void)bytes;
  return messages;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = terrain::fuzz::WriteScratchFile("input.mcap", data, size);
  try {
    (void)ReadAll(path);
  } catch (const mcap::McapError&) {
  }
  bool recovered = false;
  try {
    (void)mcap::Recover(path);
    recovered = true;
  } catch (const mcap::McapError&) {
    // Not MCAP at all (bad magic or header): nothing to recover.
  }
  if (recovered) {
    try {
      (void)ReadAll(path);
    } catch (const mcap::McapError& e) {
      // A recovered file must be valid MCAP: this is a finding.
      std::fprintf(stderr, "recovered file does not read back: %s\n", e.what());
      __builtin_trap();
    }
  }
  return 0;
}
