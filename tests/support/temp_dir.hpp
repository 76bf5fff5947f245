// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A fresh, uniquely named directory under the system temp dir, removed with its contents when the
/// object goes (test helper).

#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>

namespace undergrowth::testing {

class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "undergrowth_test_") {
    std::random_device device;
    const std::filesystem::path base = std::filesystem::temp_directory_path();
    for (int attempt = 0; attempt < 100; ++attempt) {
      const std::filesystem::path candidate = base / (prefix + std::to_string(device()));
      if (std::filesystem::create_directory(candidate)) {
        path_ = candidate;
        return;
      }
    }
    throw std::runtime_error("cannot create a temporary directory");
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::filesystem::path operator/(const std::string& name) const {
    return path_ / name;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace undergrowth::testing
