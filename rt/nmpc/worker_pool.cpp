#include "rt/nmpc/worker_pool.hpp"

#include <algorithm>

namespace sai::rt::nmpc {

WorkerPool::WorkerPool(int threads) : threads_(std::max(1, threads)) {
  workers_.reserve(static_cast<std::size_t>(threads_ - 1));
  for (int w = 1; w < threads_; ++w) workers_.emplace_back([this, w] { worker_main(w); });
}

WorkerPool::~WorkerPool() {
  stop_.store(true, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  generation_.notify_all();
  for (auto& t : workers_) t.join();
}

namespace {
void chunk(int n, int parts, int w, int& b, int& e) {
  const int base = n / parts;
  const int rem = n % parts;
  b = w * base + std::min(w, rem);
  e = b + base + (w < rem ? 1 : 0);
}
}  // namespace

void WorkerPool::run(int n, Body body, void* ctx) noexcept {
  if (threads_ == 1 || n <= 1) {
    body(ctx, 0, 0, n);
    return;
  }
  body_ = body;
  ctx_ = ctx;
  n_ = n;
  pending_.store(threads_ - 1, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  generation_.notify_all();
  int b = 0;
  int e = 0;
  chunk(n, threads_, 0, b, e);
  body(ctx, 0, b, e);
  int left = pending_.load(std::memory_order_acquire);
  for (int spin = 0; left != 0 && spin < 20000; ++spin)
    left = pending_.load(std::memory_order_acquire);
  while (left != 0) {
    pending_.wait(left, std::memory_order_acquire);
    left = pending_.load(std::memory_order_acquire);
  }
}

void WorkerPool::worker_main(int w) noexcept {
  std::uint64_t seen = 0;
  for (;;) {
    std::uint64_t g = generation_.load(std::memory_order_acquire);
    for (int spin = 0; g == seen && spin < 2000; ++spin)
      g = generation_.load(std::memory_order_acquire);
    while (g == seen) {
      generation_.wait(seen, std::memory_order_acquire);
      g = generation_.load(std::memory_order_acquire);
    }
    seen = g;
    if (stop_.load(std::memory_order_acquire)) return;
    int b = 0;
    int e = 0;
    chunk(n_, threads_, w, b, e);
    if (b < e) body_(ctx_, w, b, e);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
  }
}

}  // namespace sai::rt::nmpc
