// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// The grid's threading idiom in one place: `threads` participants (the caller and
/// threads - 1 pooled workers) each take a fixed share of the work, so results never depend on
/// scheduling. With one participant everything runs inline on the caller.

#include <cstddef>
#include <memory>
#include <utility>

#include "undergrowth/detail/thread_pool.hpp"

namespace undergrowth::detail {

class Workers {
 public:
  /// `threads` >= 1 participants (values below 1 mean 1).
  explicit Workers(int threads)
      : pool_(threads > 1 ? std::make_unique<ThreadPool>(threads) : nullptr) {}

  /// Number of participants of each run.
  [[nodiscard]] int size() const noexcept { return pool_ ? pool_->size() : 1; }

  /// Calls fn(t) once for each participant t in [0, size()) and waits for all.
  template <typename F>
  void run(F&& fn) {
    if (pool_) {
      pool_->run(std::forward<F>(fn));
    } else {
      fn(0);
    }
  }

  /// Splits [0, n) into size() contiguous ranges (detail::split_range) and calls
  /// fn(begin, end, t) for participant t's range, all concurrently.
  template <typename F>
  void for_ranges(std::size_t n, F&& fn) {
    run([&](int t) {
      const Range r = split_range(n, size(), t);
      fn(r.begin, r.end, t);
    });
  }

  /// Calls fn(i) for every i in [0, n), each participant over its contiguous range.
  template <typename F>
  void for_each(std::size_t n, F&& fn) {
    for_ranges(n, [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t i = begin; i < end; ++i) fn(i);
    });
  }

 private:
  std::unique_ptr<ThreadPool> pool_;
};

}  // namespace undergrowth::detail
