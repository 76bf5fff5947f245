// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/atomic_file.hpp"

#include <cstdint>
#include <cstdio>
#include <random>

#include "undergrowth/io/atomic_file.hpp"

namespace undergrowth::apps {

std::filesystem::path temporary_path_for(const std::filesystem::path& file) {
  std::random_device device;
  const std::uint64_t value = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  char suffix[17];
  std::snprintf(suffix, sizeof(suffix), "%016llx", static_cast<unsigned long long>(value));
  std::filesystem::path tmp = file;
  tmp += std::string(".tmp-") + suffix;
  return tmp;
}

void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(const std::filesystem::path& tmp)>& writer) {
  io::write_file_atomically(file, writer);
}

void write_bytes_atomically(const std::filesystem::path& file, const void* data, std::size_t size) {
  io::write_file_atomically(file, data, size);
}

void write_text_atomically(const std::filesystem::path& file, const std::string& text) {
  io::write_file_atomically(file, text.data(), text.size());
}

}  // namespace undergrowth::apps
