// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A small fork-join pool owned by one GroundGrid (no global state): run(fn) calls fn(t) once
/// for every participant t in [0, size()), t = 0 on the calling thread, and returns when all
/// are done. Workers spin briefly on each new job and then sleep on a condition variable.

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace undergrowth::detail {

class ThreadPool {
 public:
  /// `participants` >= 1 threads take part in each run(), the caller included.
  explicit ThreadPool(int participants) : size_(participants < 1 ? 1 : participants) {
    workers_.reserve(static_cast<std::size_t>(size_ - 1));
    for (int t = 1; t < size_; ++t) workers_.emplace_back([this, t] { work(t); });
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_.store(true, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (std::thread& w : workers_) w.join();
  }

  [[nodiscard]] int size() const noexcept { return size_; }

  /// Calls fn(t) for t in [0, size()) concurrently and waits for all. Not reentrant; one run()
  /// at a time. Rethrows the first exception thrown by any participant.
  template <typename F>
  void run(F&& fn) {
    if (size_ == 1) {
      fn(0);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    job_ctx_ = static_cast<void*>(&fn);
    job_call_ = [](void* ctx, int t) {
      (*static_cast<Fn*>(ctx))(t);
    };
    error_ = nullptr;
    pending_.store(size_ - 1, std::memory_order_relaxed);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    try {
      fn(0);
    } catch (...) {
      record_error();
    }
    for (int spin = 0; pending_.load(std::memory_order_acquire) != 0; ++spin) {
      if (spin > kSpins) {
        std::unique_lock<std::mutex> lock(mutex_);
        done_.wait(lock, [this] { return pending_.load(std::memory_order_acquire) == 0; });
        break;
      }
      std::this_thread::yield();
    }
    if (error_) std::rethrow_exception(error_);
  }

 private:
  static constexpr int kSpins = 200;

  void record_error() {
    std::lock_guard<std::mutex> lock(error_mutex_);
    if (!error_) error_ = std::current_exception();
  }

  void work(int t) {
    unsigned seen = 0;
    for (;;) {
      // Wait for a new generation: spin a little (jobs come in quick succession), then sleep.
      unsigned g = generation_.load(std::memory_order_acquire);
      for (int spin = 0; g == seen && spin < kSpins; ++spin) {
        std::this_thread::yield();
        g = generation_.load(std::memory_order_acquire);
      }
      if (g == seen) {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
        g = generation_.load(std::memory_order_acquire);
      }
      seen = g;
      if (stop_.load(std::memory_order_relaxed)) return;
      try {
        job_call_(job_ctx_, t);
      } catch (...) {
        record_error();
      }
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard<std::mutex> lock(mutex_);
        done_.notify_one();
      }
    }
  }

  int size_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  std::atomic<unsigned> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};  // set before the generation bump that workers see
  void* job_ctx_ = nullptr;
  void (*job_call_)(void*, int) = nullptr;
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

/// Splits [0, n) into `parts` contiguous ranges; range `t` is [begin, end).
struct Range {
  std::size_t begin = 0;
  std::size_t end = 0;
};
inline Range split_range(std::size_t n, int parts, int t) noexcept {
  const auto p = static_cast<std::size_t>(parts);
  const auto i = static_cast<std::size_t>(t);
  return {n * i / p, n * (i + 1) / p};
}

}  // namespace undergrowth::detail
