#include "terrain/core/atomic_file.h"

#include <fcntl.h>
#include <linux/falloc.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <streambuf>
#include <utility>
#include <vector>

namespace terrain {
namespace {

std::string OsError(int error) { return std::strerror(error); }

}  // namespace

// --- OutputFile ---------------------------------------------------------------------------

OutputFile::OutputFile(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) throw FileError(path + ": cannot open for writing: " + OsError(errno));
}

OutputFile::~OutputFile() {
  if (fd_ >= 0) ::close(fd_);
}

OutputFile::OutputFile(OutputFile&& other) noexcept
    : path_(std::move(other.path_)), fd_(std::exchange(other.fd_, -1)), position_(other.position_) {}

OutputFile& OutputFile::operator=(OutputFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
    position_ = other.position_;
  }
  return *this;
}

void OutputFile::Write(const void* data, size_t size) {
  if (fd_ < 0) throw FileError(path_ + ": write on a closed file");
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd_, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileError(path_ + ": write failed at byte " + std::to_string(position_) + ": " + OsError(errno));
    }
    if (n == 0) {  // not expected from a regular file; do not spin
      throw FileError(path_ + ": write failed at byte " + std::to_string(position_) + ": wrote nothing");
    }
    p += n;
    size -= static_cast<size_t>(n);
    position_ += static_cast<uint64_t>(n);
  }
}

void OutputFile::Sync() {
  if (fd_ < 0) throw FileError(path_ + ": sync on a closed file");
  if (::fdatasync(fd_) != 0) throw FileError(path_ + ": fdatasync failed: " + OsError(errno));
}

void OutputFile::Truncate(uint64_t size) {
  if (fd_ < 0) throw FileError(path_ + ": truncate on a closed file");
  if (::ftruncate(fd_, static_cast<off_t>(size)) != 0 ||
      ::lseek(fd_, static_cast<off_t>(size), SEEK_SET) < 0) {
    throw FileError(path_ + ": cannot truncate to " + std::to_string(size) + " bytes: " + OsError(errno));
  }
  position_ = size;
}

bool OutputFile::Reserve(uint64_t offset, uint64_t length) {
  if (fd_ < 0) throw FileError(path_ + ": reserve on a closed file");
  if (length == 0) return true;
  int result;
  do {
    result = ::fallocate(fd_, FALLOC_FL_KEEP_SIZE, static_cast<off_t>(offset), static_cast<off_t>(length));
  } while (result != 0 && errno == EINTR);
  if (result == 0) return true;
  if (errno == EOPNOTSUPP || errno == ENOSYS) return false;
  throw FileError(path_ + ": no room for " + std::to_string(length) + " bytes at byte " + std::to_string(offset) +
                  ": " + OsError(errno));
}

void OutputFile::Close() {
  if (fd_ < 0) return;
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) throw FileError(path_ + ": close failed: " + OsError(errno));
}

// --- AtomicFile ---------------------------------------------------------------------------

// A put area in front of the OutputFile; the first write error is kept (the stream only
// learns "bad") and every later write fails.
class AtomicFile::Buffer : public std::streambuf {
 public:
  explicit Buffer(OutputFile* file) : file_(file), data_(size_t(1) << 16) { Reset(); }

  // Writes the put area out; false (error() set) on failure.
  bool Drain() {
    if (!error_.empty()) return false;
    const size_t n = static_cast<size_t>(pptr() - pbase());
    if (n > 0) {
      try {
        file_->Write(pbase(), n);
      } catch (const FileError& e) {
        error_ = e.what();
        return false;
      }
    }
    Reset();
    return true;
  }
  const std::string& error() const { return error_; }

 protected:
  int_type overflow(int_type ch) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n >= static_cast<std::streamsize>(data_.size())) {  // large pieces bypass the buffer
      if (!Drain()) return 0;
      try {
        file_->Write(s, static_cast<size_t>(n));
      } catch (const FileError& e) {
        error_ = e.what();
        return 0;
      }
      return n;
    }
    return std::streambuf::xsputn(s, n);
  }
  int sync() override { return Drain() ? 0 : -1; }

 private:
  void Reset() { setp(data_.data(), data_.data() + data_.size()); }
  OutputFile* file_;
  std::vector<char> data_;
  std::string error_;
};

AtomicFile::AtomicFile(std::string target) : target_(std::move(target)), temp_(TempPathFor(target_)) {
  try {
    file_ = OutputFile(temp_);
  } catch (const FileError& e) {
    Fail(e.what());
  }
  buffer_ = std::make_unique<Buffer>(&file_);
}

AtomicFile::~AtomicFile() {
  if (renamed_ || keep_) return;
  stream_.reset();
  buffer_.reset();
  file_ = OutputFile();  // closes
  std::remove(temp_.c_str());
}

std::ostream& AtomicFile::stream() {
  if (!stream_) stream_ = std::make_unique<std::ostream>(buffer_.get());
  return *stream_;
}

void AtomicFile::Write(std::string_view bytes) {
  if (finished_) Fail("write after Finish()");
  if (!buffer_->Drain()) Fail(buffer_->error());
  try {
    file_.Write(bytes.data(), bytes.size());
  } catch (const FileError& e) {
    Fail(e.what());
  }
}

void AtomicFile::Finish() {
  if (finished_) return;
  if (!buffer_->Drain()) Fail(buffer_->error());
  if (stream_ && !stream_->good()) Fail(temp_ + ": the data could not be serialized");
  try {
    file_.Sync();
    file_.Close();
  } catch (const FileError& e) {
    Fail(e.what());
  }
  finished_ = true;
}

void AtomicFile::Rename() {
  Finish();
  if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
    Fail("cannot rename " + temp_ + " to " + target_ + ": " + OsError(errno));
  }
  renamed_ = true;
}

void AtomicFile::Commit() {
  Rename();
  SyncDirectory(DirectoryOf(target_));
}

void AtomicFile::Fail(const std::string& what) const {
  throw FileError(target_ + " not written (" + what + "); the previous file, if any, is kept");
}

// --- Free functions -----------------------------------------------------------------------

std::string TempPathFor(const std::string& target) { return target + ".tmp"; }

void WriteFileAtomically(const std::string& path, std::string_view bytes) {
  AtomicFile file(path);
  file.Write(bytes);
  file.Commit();
}

void SyncDirectory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw FileError(dir + ": cannot open the directory to sync it: " + OsError(errno));
  const int result = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (result != 0) throw FileError(dir + ": directory fsync failed: " + OsError(error));
}

std::string DirectoryOf(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

}  // namespace terrain
