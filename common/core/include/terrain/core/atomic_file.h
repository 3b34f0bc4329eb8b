#pragma once
// Checked file output, and files that are either complete or not there at all.
//
// OutputFile: a file descriptor opened for writing whose every write (partial writes and EINTR
// retried), fdatasync and close is checked. A failure throws FileError naming the file, what
// failed and the OS error: "run.mcap: write failed at byte 1048576: No space left on device".
//
// AtomicFile: writes TARGET.tmp in the target's directory (same file system, so the rename is
// atomic), checks every write, fdatasyncs and closes it, renames it over TARGET and fsyncs the
// directory. A failure at any step (ENOSPC, EIO, SIGKILL at any moment) leaves the previous
// TARGET as it was; a failure this process sees also removes TARGET.tmp and throws FileError
// naming TARGET and the OS error. A crash can leave a stale TARGET.tmp behind, which the next
// AtomicFile for TARGET replaces.
//
//   terrain::AtomicFile file(dir + "/map_state.pb");
//   if (!state.SerializeToOstream(&file.stream())) ...;  // errors surface in Commit()
//   file.Commit();
//
// Several files that must change together (e.g. the octree snapshot's pair): Finish() each, then
// Rename() them in an order the reader understands (see semantic_octree/lib/src/snapshot.cpp).
#include <cstdint>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace terrain {

class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OutputFile {
 public:
  OutputFile() = default;
  // Creates or truncates `path` (mode 0666 less the umask). Throws FileError.
  explicit OutputFile(const std::string& path);
  ~OutputFile();  // closes; errors are ignored there (call Close() to see them)
  OutputFile(OutputFile&& other) noexcept;
  OutputFile& operator=(OutputFile&& other) noexcept;
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // Appends at the current position. Throws FileError; after a failure the file holds an
  // unknown part of `data` (Truncate() back to a known size to discard it).
  void Write(const void* data, size_t size);
  // fdatasync: the data (and the size) are on the device. Throws FileError.
  void Sync();
  // Cuts the file to `size` bytes [bytes] and continues writing there. Throws FileError.
  void Truncate(uint64_t size);
  // Allocates the space of bytes [offset, offset + length) [bytes] without changing the file
  // size (fallocate, FALLOC_FL_KEEP_SIZE), so that later writes there cannot fail for want of
  // space (on file systems that allocate in place: ext4, xfs, tmpfs). Returns false when the
  // file system cannot do it; throws FileError when there is no such space (ENOSPC).
  bool Reserve(uint64_t offset, uint64_t length);
  // Closes; a close error (EIO, ENOSPC on some file systems) throws FileError. Idempotent.
  void Close();

  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  uint64_t position() const { return position_; }  // bytes written so far [bytes]

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t position_ = 0;
};

class AtomicFile {
 public:
  // Creates TARGET.tmp (replacing a stale one). Throws FileError.
  explicit AtomicFile(std::string target);
  // Unless renamed or kept: closes and removes TARGET.tmp (the target is untouched).
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // A buffered stream into TARGET.tmp (64 KiB). Its I/O errors are not lost: the next
  // Write(), Finish() or Commit() throws them.
  std::ostream& stream();
  // Appends bytes (after what stream() holds). Throws FileError.
  void Write(std::string_view bytes);
  // Flushes, fdatasyncs and closes TARGET.tmp: complete on the device under its temporary
  // name. Throws FileError naming TARGET and the OS error (e.g. ENOSPC), or saying that the
  // stream failed without an OS error (a serializer gave up). Idempotent.
  void Finish();
  // Renames TARGET.tmp over TARGET (after Finish()); TARGET.tmp is gone afterwards. Throws
  // FileError (the target is then unchanged). Does not sync the directory.
  void Rename();
  // Finish(), Rename(), SyncDirectory() of the target's directory.
  void Commit();
  // The destructor leaves TARGET.tmp in place from now on (it is part of a multi-file commit).
  void Keep() { keep_ = true; }

  const std::string& target() const { return target_; }
  const std::string& temp_path() const { return temp_; }

 private:
  class Buffer;
  [[noreturn]] void Fail(const std::string& what) const;
  std::string target_;
  std::string temp_;
  OutputFile file_;
  std::unique_ptr<Buffer> buffer_;
  std::unique_ptr<std::ostream> stream_;
  bool finished_ = false;
  bool renamed_ = false;
  bool keep_ = false;
};

// The temporary name AtomicFile uses for `target`: TARGET.tmp.
std::string TempPathFor(const std::string& target);
// AtomicFile(path), Write(bytes), Commit().
void WriteFileAtomically(const std::string& path, std::string_view bytes);
// fsync of a directory: the creations and renames in it are on the device. Throws FileError.
void SyncDirectory(const std::string& dir);
// The directory of `path` ("." for a bare file name).
std::string DirectoryOf(const std::string& path);

}  // namespace terrain
