// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// SHA-256 (FIPS 180-4) for the run manifest (summary.json lists every output's digest). Small
/// and dependency-free; not constant-time, not meant for secrets.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace undergrowth::cli {

/// Incremental SHA-256: update() any number of times, then hex_digest() once.
class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  /// The digest as 64 lowercase hex digits. Ends the computation (further calls are a logic
  /// error). @throws std::logic_error when called twice.
  std::string hex_digest();

 private:
  void compress(const std::uint8_t* block);

  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t total_bytes_ = 0;
  bool finished_ = false;
};

/// SHA-256 of a byte string, as 64 lowercase hex digits.
std::string sha256_hex(const void* data, std::size_t size);

/// Size [bytes] and SHA-256 of a file, read in chunks.
struct FileDigest {
  std::uintmax_t bytes = 0;
  std::string sha256;
};
/// @throws std::runtime_error naming `file` when it cannot be read.
FileDigest digest_file(const std::filesystem::path& file);

}  // namespace undergrowth::cli
