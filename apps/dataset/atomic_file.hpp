// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Atomic output: a file either appears complete or not at all. Everything the CLI and the
/// simulator write goes through here, so an interrupted run never leaves a half-written file
/// under its final name. These forward to undergrowth/io/atomic_file.hpp (exclusive temporary file
/// beside the target, never following a planted symlink, fsync before and after the rename).

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>

namespace undergrowth::apps {

/// A fresh candidate temporary name for `file`: "<file>.tmp-<16 random hex digits>" in the same
/// directory (so the final rename stays on one file system). Unpredictable; it is only a name:
/// write_file_atomically() creates its own temporary file exclusively, never at this path.
[[nodiscard]] std::filesystem::path temporary_path_for(const std::filesystem::path& file);

/// Calls `writer(tmp)` to write the temporary file (it exists, empty, created exclusively for
/// this call; the writer writes it in place), then renames it onto `file` (replacing an existing
/// file). If `writer` throws, or the rename fails, the temporary file is removed, `file` is left
/// untouched and the exception propagates (a rename failure throws std::runtime_error naming
/// `file`).
void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(const std::filesystem::path& tmp)>& writer);

/// Writes `text` to `file` atomically. @throws std::runtime_error naming `file`.
void write_text_atomically(const std::filesystem::path& file, const std::string& text);

/// Writes raw bytes to `file` atomically. @throws std::runtime_error naming `file`.
void write_bytes_atomically(const std::filesystem::path& file, const void* data, std::size_t size);

}  // namespace undergrowth::apps
