// SPDX-License-Identifier: BSD-3-Clause
#include "dataset/atomic_file.hpp"

#include <fstream>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

namespace undergrowth::apps {

std::filesystem::path temporary_path_for(const std::filesystem::path& file) {
  std::filesystem::path tmp = file;
  tmp += ".tmp-" + std::to_string(static_cast<long long>(::getpid()));
  return tmp;
}

void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(const std::filesystem::path& tmp)>& writer) {
  const std::filesystem::path tmp = temporary_path_for(file);
  try {
    writer(tmp);
    std::error_code ec;
    std::filesystem::rename(tmp, file, ec);
    if (ec) {
      throw std::runtime_error(file.string() + ": cannot write (renaming " +
                               tmp.filename().string() + " failed: " + ec.message() + ")");
    }
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

void write_bytes_atomically(const std::filesystem::path& file, const void* data, std::size_t size) {
  write_file_atomically(file, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(file.string() + ": cannot open for writing");
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) throw std::runtime_error(file.string() + ": write error (disk full?)");
  });
}

void write_text_atomically(const std::filesystem::path& file, const std::string& text) {
  write_bytes_atomically(file, text.data(), text.size());
}

}  // namespace undergrowth::apps
