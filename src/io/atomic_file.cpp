// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/io/atomic_file.hpp"

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace undergrowth::io {

namespace {

[[noreturn]] void fail(const std::filesystem::path& target, const std::string& problem) {
  throw std::runtime_error(target.string() + ": " + problem);
}

std::string errno_text(int error) {
  return std::strerror(error);
}

// 16 hex digits from the system's entropy source (not a seeded PRNG: names must not be
// predictable from earlier ones).
std::string random_suffix() {
  std::random_device device;
  const std::uint64_t value = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(value));
  return text;
}

std::filesystem::path folder_of(const std::filesystem::path& file) {
  const std::filesystem::path parent = file.parent_path();
  return parent.empty() ? std::filesystem::path(".") : parent;
}

}  // namespace

AtomicFile::AtomicFile(std::filesystem::path target,
                       const std::function<std::string()>& next_suffix)
    : target_(std::move(target)) {
  if (target_.filename().empty()) fail(target_, "cannot write: not a file name");
  constexpr int kTries = 100;
  for (int attempt = 0; attempt < kTries; ++attempt) {
    std::filesystem::path candidate = target_;
    candidate += ".tmp-" + (next_suffix ? next_suffix() : random_suffix());
    const int fd =
        ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd >= 0) {
      fd_ = fd;
      temp_ = std::move(candidate);
      return;
    }
    const int error = errno;
    if (error == EEXIST || error == EINTR) continue;  // taken (maybe a planted symlink): next name
    fail(target_, "cannot open for writing: cannot create a temporary file in " +
                      folder_of(target_).string() + " (" + errno_text(error) + ")");
  }
  fail(target_, "cannot open for writing: no free temporary file name after " +
                    std::to_string(kTries) + " tries in " + folder_of(target_).string());
}

AtomicFile::~AtomicFile() {
  discard();
}

void AtomicFile::discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!committed_ && !temp_.empty()) {
    ::unlink(temp_.c_str());  // never follows a symlink
    temp_.clear();
  }
}

void AtomicFile::write(const void* data, std::size_t size) {
  if (fd_ < 0) fail(target_, "write after commit");
  const char* bytes = static_cast<const char*>(data);
  while (size > 0) {
    const ::ssize_t n = ::write(fd_, bytes, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(target_, "write error (" + errno_text(errno) + ")");
    }
    if (n == 0) fail(target_, "write error (no progress; disk full?)");
    bytes += n;
    size -= static_cast<std::size_t>(n);
  }
}

void AtomicFile::commit() {
  if (fd_ < 0) fail(target_, "commit called twice");
  if (::fsync(fd_) != 0) fail(target_, "write error: fsync failed (" + errno_text(errno) + ")");
  // The name must still be our file: a writer that reopened it by name, or someone with write
  // access to the folder, could have put something else there.
  struct stat ours {};
  struct stat named {};
  if (::fstat(fd_, &ours) != 0 || ::lstat(temp_.c_str(), &named) != 0 || !S_ISREG(named.st_mode) ||
      ours.st_dev != named.st_dev || ours.st_ino != named.st_ino) {
    fail(target_, "cannot write: the temporary file " + temp_.filename().string() +
                      " was replaced or removed during the write");
  }
  if (::close(fd_) != 0) {
    fd_ = -1;
    fail(target_, "write error: close failed (" + errno_text(errno) + ")");
  }
  fd_ = -1;
  if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
    fail(target_, "cannot write (renaming " + temp_.filename().string() +
                      " failed: " + errno_text(errno) + ")");
  }
  committed_ = true;
  // The rename is durable once the folder is: fsync it (EINVAL: the file system cannot).
  const int dir = ::open(folder_of(target_).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    const bool synced = ::fsync(dir) == 0 || errno == EINVAL;
    const int error = errno;
    ::close(dir);
    if (!synced)
      fail(target_, "written, but fsync of its folder failed (" + errno_text(error) + ")");
  }
}

void write_file_atomically(const std::filesystem::path& file, const void* data, std::size_t size) {
  AtomicFile out(file);
  out.write(data, size);
  out.commit();
}

void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(const std::filesystem::path& tmp)>& writer) {
  AtomicFile out(file);
  writer(out.temporary_path());
  out.commit();
}

}  // namespace undergrowth::io
