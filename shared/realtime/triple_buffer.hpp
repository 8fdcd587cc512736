// TripleBuffer: latest-value-wins hand-off from one writer thread to one reader thread.
//
// Promises:
//  * Wait-free for both sides: publish() and update() are one atomic exchange each; neither
//    side ever waits for, or is blocked by, the other. No locks, no heap allocation after
//    construction (the three buffers are inline in the object).
//  * The reader never sees a torn value: read() returns a buffer the writer no longer touches
//    until the reader lets go of it with the next update().
//  * update() acquires the most recently published value; intermediate values published
//    between two update() calls are dropped (that is the point: plans, goals, snapshots).
//  * Values are seen in publish order: successive successful update() calls never go back
//    to an older publish.
// Roles: exactly one writer thread (write_buffer/publish/write) and one reader thread
// (update/read/read_latest). published_count() may be called from anywhere.
// Serves latest-value hand-off (plans, goals, state snapshots) in sai-rt (DESIGN.md §3).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

#include "shared/realtime/cache_line.hpp"

namespace sai::realtime {

template <class T>
class TripleBuffer {
  static_assert(std::is_default_constructible_v<T>,
                "TripleBuffer: T must be default-constructible");
  static_assert(std::is_copy_assignable_v<T>, "TripleBuffer: T must be copy-assignable");

 public:
  // All three buffers start value-initialised; read() returns T{} until the first update()
  // that returns true.
  TripleBuffer() = default;
  // All three buffers start as copies of initial (so read() is meaningful immediately).
  explicit TripleBuffer(const T& initial) {
    for (Slot& s : slots_) s.value = initial;
  }
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  // ---- writer side ----

  // The writer's private buffer. Its contents are whatever an older publish left there (not
  // necessarily the last value written): overwrite every field you care about, then publish().
  T& write_buffer() noexcept { return slots_[write_index_].value; }

  // Makes the write buffer the newest published value and takes a free buffer to write next.
  void publish() noexcept {
    const std::uint8_t prev = shared_.exchange(static_cast<std::uint8_t>(write_index_ | kFreshBit),
                                               std::memory_order_acq_rel);
    write_index_ = static_cast<std::uint8_t>(prev & kIndexMask);
    published_.fetch_add(1, std::memory_order_relaxed);
  }

  // Copies value into the write buffer and publishes it.
  void write(const T& value) noexcept(std::is_nothrow_copy_assignable_v<T>) {
    write_buffer() = value;
    publish();
  }

  // ---- reader side ----

  // Swaps in the newest published buffer if one arrived since the last call; true if so.
  bool update() noexcept {
    if ((shared_.load(std::memory_order_relaxed) & kFreshBit) == 0) return false;
    const std::uint8_t prev = shared_.exchange(read_index_, std::memory_order_acq_rel);
    read_index_ = static_cast<std::uint8_t>(prev & kIndexMask);
    return true;
  }

  // The buffer acquired by the last successful update() (T{} / initial before any).
  const T& read() const noexcept { return slots_[read_index_].value; }

  // update(), then copies read() into out; returns whether the value was new. out is always
  // written (with the latest value the reader holds), so it is never left uninitialised.
  bool read_latest(T& out) noexcept(std::is_nothrow_copy_assignable_v<T>) {
    const bool fresh = update();
    out = read();
    return fresh;
  }

  // ---- either side ----

  // Total number of publish() calls so far (relaxed: a counter, not a synchronisation point).
  std::uint64_t published_count() const noexcept {
    return published_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr std::uint8_t kIndexMask = 0x3;
  static constexpr std::uint8_t kFreshBit = 0x4;

  struct alignas(kCacheLineSize) Slot {
    T value{};
  };

  std::array<Slot, 3> slots_{};
  // Index of the middle (shared) buffer, plus kFreshBit when it holds an unread publish.
  alignas(kCacheLineSize) std::atomic<std::uint8_t> shared_{1};
  alignas(kCacheLineSize) std::uint8_t write_index_ = 0;  // writer-owned
  std::atomic<std::uint64_t> published_{0};               // written by the writer only
  alignas(kCacheLineSize) std::uint8_t read_index_ = 2;   // reader-owned
};

}  // namespace sai::realtime
