// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Atomic, hijack-proof output files (compiled: link undergrowth::io). A file either appears
/// complete under its final name or not at all, and writing it never follows a symlink that
/// someone planted in the output folder:
/// - the temporary file is created beside the target as "<name>.tmp-<16 random hex digits>" with
///   open(O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644): an existing entry of that name (file or
///   symlink) is never opened, another name is drawn instead (EEXIST);
/// - the data is fsync'ed before the rename onto the target, the folder after it;
/// - on any failure the temporary file is removed and an existing target is left untouched.
/// POSIX only. Errors throw std::runtime_error whose message starts with the target's path.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace undergrowth::io {

/// One temporary file for one target: create, write, then commit() (rename onto the target) or
/// let the destructor remove it. Not copyable; not thread-safe.
class AtomicFile {
 public:
  /// Creates the temporary file exclusively in `target`'s folder. `next_suffix` supplies the name
  /// suffixes to try (a name already taken is skipped, up to 100 tries); empty = random.
  /// @throws std::runtime_error naming `target` when no temporary file can be created (missing or
  /// unwritable folder, ...).
  explicit AtomicFile(std::filesystem::path target,
                      const std::function<std::string()>& next_suffix = {});
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  [[nodiscard]] const std::filesystem::path& target() const noexcept { return target_; }
  /// The temporary file's path (beside the target).
  [[nodiscard]] const std::filesystem::path& temporary_path() const noexcept { return temp_; }

  /// Appends `size` bytes. @throws std::runtime_error naming the target (disk full, ...).
  void write(const void* data, std::size_t size);

  /// fsyncs the data, checks that the temporary name still refers to the file created here (not
  /// replaced behind our back), renames it onto the target and fsyncs the folder.
  /// @throws std::runtime_error naming the target; the temporary file is then removed.
  void commit();

 private:
  void discard() noexcept;

  std::filesystem::path target_;
  std::filesystem::path temp_;
  int fd_ = -1;
  bool committed_ = false;
};

/// Writes `size` bytes to `file` atomically. @throws std::runtime_error naming `file`.
void write_file_atomically(const std::filesystem::path& file, const void* data, std::size_t size);

/// Writes `bytes` to `file` atomically. @throws std::runtime_error naming `file`.
inline void write_file_atomically(const std::filesystem::path& file, std::string_view bytes) {
  write_file_atomically(file, bytes.data(), bytes.size());
}

/// For writers that open a file by name: calls `writer(tmp)` with the (existing, empty, exclusively
/// created) temporary file, which it must write in place, then commits as AtomicFile::commit().
/// If `writer` throws, or the commit fails, the temporary file is removed, `file` is untouched
/// and the exception propagates.
void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(const std::filesystem::path& tmp)>& writer);

}  // namespace undergrowth::io
