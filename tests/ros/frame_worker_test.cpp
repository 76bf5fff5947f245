// SPDX-License-Identifier: BSD-3-Clause
// FrameWorker (apps/ros_node/frame_worker.hpp): paced mode runs every job in order; live mode
// keeps only the newest waiting job and counts the dropped ones; push() never runs a job.

#include "ros_node/frame_worker.hpp"

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

namespace {

using undergrowth::ros_node::FrameWorker;

// Holds the worker inside its first job until open() (so later pushes pile up).
class Gate {
 public:
  void wait_open() {
    std::unique_lock<std::mutex> lock(mutex_);
    entered_ = true;
    changed_.notify_all();
    changed_.wait(lock, [this] { return open_; });
  }
  void wait_entered() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [this] { return entered_; });
  }
  void open() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      open_ = true;
    }
    changed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  bool entered_ = false;
  bool open_ = false;
};

}  // namespace

TEST_CASE("FrameWorker paced: every job, in order, none dropped") {
  Gate gate;
  std::vector<int> seen;  // the worker thread's until wait_idle()
  FrameWorker<int> worker(FrameWorker<int>::Mode::kPaced, [&](int& job) {
    if (job == 0) gate.wait_open();
    seen.push_back(job);
  });
  worker.push(0);
  gate.wait_entered();
  for (int i = 1; i < 50; ++i) CHECK(worker.push(i));  // returns at once while job 0 runs
  CHECK(worker.waiting() == 49);
  gate.open();
  worker.wait_idle();
  REQUIRE(seen.size() == 50);
  for (int i = 0; i < 50; ++i) CHECK(seen[static_cast<std::size_t>(i)] == i);
  CHECK(worker.dropped() == 0);
  CHECK(worker.processed() == 50);
  CHECK(worker.pushed() == 50);
}

TEST_CASE("FrameWorker live: the newest waiting job replaces older ones, which are counted") {
  Gate gate;
  std::vector<int> seen;
  FrameWorker<int> worker(FrameWorker<int>::Mode::kLatest, [&](int& job) {
    if (job == 0) gate.wait_open();
    seen.push_back(job);
  });
  CHECK(worker.push(0));
  gate.wait_entered();
  CHECK(worker.push(1));        // waits
  CHECK_FALSE(worker.push(2));  // drops 1
  CHECK_FALSE(worker.push(3));  // drops 2
  CHECK(worker.waiting() == 1);
  CHECK(worker.dropped() == 2);
  gate.open();
  worker.wait_idle();
  CHECK(seen == std::vector<int>{0, 3});
  CHECK(worker.processed() == 2);
  CHECK(worker.pushed() == 4);
}

TEST_CASE("FrameWorker: a throwing job is counted, the worker goes on, stop ends it") {
  std::vector<int> seen;
  auto worker = std::make_unique<FrameWorker<int>>(FrameWorker<int>::Mode::kPaced, [&](int& job) {
    if (job == 1) throw std::runtime_error("bad frame");
    seen.push_back(job);
  });
  for (int i = 0; i < 3; ++i) worker->push(i);
  worker->wait_idle();
  CHECK(seen == std::vector<int>{0, 2});
  CHECK(worker->failed() == 1);
  CHECK(worker->processed() == 3);
  worker->stop();
  worker->push(7);  // ignored after stop
  worker->wait_idle();
  worker->join();
  worker->join();  // idempotent
  worker.reset();
  CHECK(seen == std::vector<int>{0, 2});
}
