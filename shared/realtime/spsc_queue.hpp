// SpscQueue: bounded, lock-free, wait-free single-producer single-consumer FIFO ring.
//
// Promises:
//  * Exactly one producer thread calls try_push and exactly one consumer thread calls try_pop
//    (they may be different threads, or the same one). Other members may be called from either.
//  * Every element pushed successfully is popped exactly once, in push order; nothing is lost
//    or duplicated. try_push returns false (and changes nothing) when the ring holds Capacity
//    elements; try_pop returns false when it is empty.
//  * No locks, no system calls, no heap allocation: storage is inline in the object, so all
//    of it is allocated when the queue itself is (construct it before the real-time loop).
//  * Each operation is O(1) and wait-free; T is copied with its trivial copy.
// Serves every-message hand-off (commands, events) between sai-rt threads (DESIGN.md §3).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

#include "shared/realtime/cache_line.hpp"

namespace sai::realtime {

template <class T, std::size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 1 && (Capacity & (Capacity - 1)) == 0,
                "SpscQueue: Capacity must be a power of two (>= 1)");
  static_assert(std::is_trivially_copyable_v<T>,
                "SpscQueue: T must be trivially copyable (fixed-size structs between threads)");
  static_assert(std::is_default_constructible_v<T>, "SpscQueue: T must be default-constructible");

 public:
  SpscQueue() = default;
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  static constexpr std::size_t capacity() { return Capacity; }

  // Producer only. Copies value into the ring; false if the ring is full.
  bool try_push(const T& value) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail - head_cache_ == Capacity) {
      // Looks full with the stale view of the consumer; refresh it once.
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail - head_cache_ == Capacity) return false;
    }
    slots_[tail & kMask] = value;
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Consumer only. Moves the oldest element into out; false (out untouched) if empty.
  bool try_pop(T& out) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head == tail_cache_) {
      // Looks empty with the stale view of the producer; refresh it once.
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head == tail_cache_) return false;
    }
    out = slots_[head & kMask];
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Number of elements at some recent instant; exact when neither side is running.
  std::size_t size_approx() const noexcept {
    const std::size_t head = head_.load(std::memory_order_acquire);
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    // The two loads are not atomic together: guard against a transiently "negative" size.
    return tail >= head ? (tail - head > Capacity ? Capacity : tail - head) : 0;
  }

  // True when no element is available (exact from the consumer's point of view).
  bool empty() const noexcept { return size_approx() == 0; }

 private:
  static constexpr std::size_t kMask = Capacity - 1;

  // Indices count pushes/pops monotonically (mod 2^64); slot = index & kMask. Using unbounded
  // counters lets the ring hold all Capacity slots (no "one empty slot" convention).

  // Consumer-owned line: its index and its cached copy of the producer's index.
  alignas(kCacheLineSize) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;
  // Producer-owned line: its index and its cached copy of the consumer's index.
  alignas(kCacheLineSize) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_ = 0;
  alignas(kCacheLineSize) std::array<T, Capacity> slots_{};
};

}  // namespace sai::realtime
