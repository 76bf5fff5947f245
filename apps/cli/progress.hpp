// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Progress lines on stderr for long runs: at most one every two seconds, none for runs that end
/// sooner, and a final line when any was printed.

#include <chrono>
#include <cstddef>
#include <string>
#include <utility>

#include <fmt/core.h>

namespace undergrowth::cli {

class ProgressReporter {
 public:
  explicit ProgressReporter(std::string label, bool quiet = false)
      : label_(std::move(label)), quiet_(quiet), start_(Clock::now()), last_(start_) {}

  void update(std::size_t done, std::size_t total) {
    if (quiet_) return;
    const Clock::time_point now = Clock::now();
    if (now - last_ < std::chrono::seconds(2)) return;
    last_ = now;
    printed_ = true;
    fmt::print(stderr, "{}: {}/{} ({:.0f} %), {:.1f} s\n", label_, done, total,
               total > 0 ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0,
               seconds());
  }
  void finish() {
    if (printed_ && !quiet_) fmt::print(stderr, "{}: done in {:.1f} s\n", label_, seconds());
  }
  [[nodiscard]] double seconds() const {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }

 private:
  using Clock = std::chrono::steady_clock;
  std::string label_;
  bool quiet_;
  Clock::time_point start_;
  Clock::time_point last_;
  bool printed_ = false;
};

}  // namespace undergrowth::cli
