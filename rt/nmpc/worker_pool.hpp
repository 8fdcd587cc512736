// WorkerPool: a fixed set of pre-started threads that run one parallel-for over [0, n) per call,
// the caller taking part as worker 0. run() allocates nothing; hand-off is through atomics
// (wait/notify), so a step costs two wake-ups per worker. threads == 1: no threads, run() calls
// the body inline.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace sai::rt::nmpc {

class WorkerPool {
 public:
  // body(worker, begin, end): worker in [0, threads()), items [begin, end).
  using Body = void (*)(void* ctx, int worker, int begin, int end);

  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return threads_; }
  // Splits [0, n) into threads() contiguous chunks and runs them; returns when all are done.
  void run(int n, Body body, void* ctx) noexcept;

 private:
  void worker_main(int w) noexcept;

  int threads_;
  std::vector<std::thread> workers_;
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
  Body body_ = nullptr;
  void* ctx_ = nullptr;
  int n_ = 0;
};

}  // namespace sai::rt::nmpc
