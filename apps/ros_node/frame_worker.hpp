// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// FrameWorker: runs a job function on its own thread, so the caller (a ROS callback) never
/// waits for an update. ROS-free.
///
/// Modes:
///  - kLatest (live): at most one job waits; a newer job replaces the waiting one, which is
///    dropped and counted (the estimator keeps up with the newest data, never lags behind).
///  - kPaced (tests, bag replay): every job is queued and processed in order; none is dropped.
/// push() only takes a mutex for a queue operation (it never runs a job).

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

namespace undergrowth::ros_node {

template <typename Job>
class FrameWorker {
 public:
  enum class Mode { kLatest, kPaced };

  /// Starts the thread. `process` runs on it, one job at a time, in push order (kPaced) or on the
  /// newest job (kLatest). An exception out of `process` ends nothing: it is counted in
  /// failed() (the job function should catch and report its own errors).
  FrameWorker(Mode mode, std::function<void(Job&)> process)
      : mode_(mode), process_(std::move(process)), thread_([this] { run(); }) {}

  /// join().
  ~FrameWorker() { join(); }
  FrameWorker(const FrameWorker&) = delete;
  FrameWorker& operator=(const FrameWorker&) = delete;

  /// Hands a job to the worker. kLatest: a job still waiting is dropped (counted). Ignored after
  /// stop(). Returns false when it dropped a waiting job.
  bool push(Job job) {
    bool dropped = false;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return true;
      if (mode_ == Mode::kLatest && !queue_.empty()) {
        dropped_ += queue_.size();
        queue_.clear();
        dropped = true;
      }
      queue_.push_back(std::move(job));
      ++pushed_;
    }
    wake_.notify_all();
    return !dropped;
  }

  /// Ends the worker after the job in progress; waiting jobs are discarded (not counted as
  /// dropped). Idempotent.
  void stop() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      queue_.clear();
    }
    wake_.notify_all();
  }

  /// stop(), then waits for the thread to end (after the job in progress). Not from a job.
  void join() {
    stop();
    if (thread_.joinable()) thread_.join();
  }

  /// Blocks until no job waits or runs (or the worker stopped).
  void wait_idle() {
    std::unique_lock<std::mutex> lock(mutex_);
    idle_.wait(lock, [this] { return stopping_ || (queue_.empty() && !busy_); });
  }

  [[nodiscard]] Mode mode() const noexcept { return mode_; }
  /// Jobs pushed (dropped ones included).
  [[nodiscard]] std::size_t pushed() const { return locked(pushed_); }
  /// Jobs replaced before they ran (kLatest only).
  [[nodiscard]] std::size_t dropped() const { return locked(dropped_); }
  /// Jobs run to the end (failed ones included).
  [[nodiscard]] std::size_t processed() const { return locked(processed_); }
  /// Jobs whose function threw.
  [[nodiscard]] std::size_t failed() const { return locked(failed_); }
  /// Jobs waiting now.
  [[nodiscard]] std::size_t waiting() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
  }

 private:
  std::size_t locked(const std::size_t& v) const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return v;
  }

  void run() {
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
        if (stopping_) break;
        job = std::move(queue_.front());
        queue_.pop_front();
        busy_ = true;
      }
      bool threw = false;
      try {
        process_(job);
      } catch (...) {
        threw = true;
      }
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        busy_ = false;
        ++processed_;
        if (threw) ++failed_;
      }
      idle_.notify_all();
    }
    idle_.notify_all();
  }

  const Mode mode_;
  std::function<void(Job&)> process_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::deque<Job> queue_;
  bool stopping_ = false;
  bool busy_ = false;
  std::size_t pushed_ = 0;
  std::size_t dropped_ = 0;
  std::size_t processed_ = 0;
  std::size_t failed_ = 0;
  std::thread thread_;  // last: starts after every other member is ready
};

}  // namespace undergrowth::ros_node
