#include "shared/realtime/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <thread>

#include "support/alloc_counter.hpp"

namespace sai::realtime {
namespace {

struct Item {
  std::uint64_t seq = 0;
  std::uint64_t check = 0;  // ~seq, to detect torn copies
};

TEST(SpscQueue, StartsEmpty) {
  SpscQueue<int, 4> q;
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(q.size_approx(), 0u);
  EXPECT_EQ(q.capacity(), 4u);
  int v = 42;
  EXPECT_FALSE(q.try_pop(v));
  EXPECT_EQ(v, 42);  // untouched on failure
}

TEST(SpscQueue, FillsToCapacityThenRejects) {
  SpscQueue<int, 8> q;
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(q.try_push(i)) << i;
  EXPECT_EQ(q.size_approx(), 8u);
  EXPECT_FALSE(q.try_push(99));
  EXPECT_EQ(q.size_approx(), 8u);
  int v = -1;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.try_pop(v));
  EXPECT_TRUE(q.empty());
}

TEST(SpscQueue, WrapsAroundPreservingFifoOrder) {
  SpscQueue<int, 4> q;
  int next_push = 0;
  int next_pop = 0;
  // Interleave pushes and pops so the indices wrap the ring many times with varying fill.
  for (int round = 0; round < 1000; ++round) {
    const int pushes = 1 + round % 4;
    for (int i = 0; i < pushes; ++i) {
      if (q.try_push(next_push)) ++next_push;
    }
    const int pops = 1 + (round * 7) % 4;
    for (int i = 0; i < pops; ++i) {
      int v = -1;
      if (!q.try_pop(v)) break;
      EXPECT_EQ(v, next_pop);
      ++next_pop;
    }
    EXPECT_LE(q.size_approx(), 4u);
    EXPECT_EQ(q.size_approx(), static_cast<std::size_t>(next_push - next_pop));
  }
  EXPECT_GT(next_pop, 1000);
}

TEST(SpscQueue, CapacityOne) {
  SpscQueue<int, 1> q;
  EXPECT_TRUE(q.try_push(1));
  EXPECT_FALSE(q.try_push(2));
  int v = 0;
  EXPECT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(q.try_push(3));
  EXPECT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 3);
}

TEST(SpscQueue, CarriesStructs) {
  SpscQueue<Item, 16> q;
  EXPECT_TRUE(q.try_push(Item{7, ~std::uint64_t{7}}));
  Item out;
  ASSERT_TRUE(q.try_pop(out));
  EXPECT_EQ(out.seq, 7u);
  EXPECT_EQ(out.check, ~std::uint64_t{7});
}

TEST(SpscQueue, PushPopDoNotAllocate) {
  SpscQueue<Item, 64> q;
  Item out;
  test::AllocationGuard g;
  for (std::uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(q.try_push(Item{i, ~i}));
    ASSERT_TRUE(q.try_pop(out));
  }
  (void)q.size_approx();
  (void)q.empty();
  EXPECT_EQ(g.count(), 0u);
}

TEST(SpscQueue, TwoThreadStressNoLossNoDuplicationInOrder) {
  constexpr std::uint64_t kItems = 2'000'000;
  // Small ring so both the full and the empty paths are hit constantly.
  auto owned = std::make_unique<SpscQueue<Item, 256>>();  // fresh per run, off the stack
  SpscQueue<Item, 256>& q = *owned;
  std::uint64_t producer_full_spins = 0;

  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems; ++i) {
      while (!q.try_push(Item{i, ~i})) {
        ++producer_full_spins;
        std::this_thread::yield();
      }
    }
  });

  std::uint64_t expected = 0;
  std::uint64_t errors = 0;
  std::uint64_t first_bad = 0;
  Item out;
  while (expected < kItems) {
    if (!q.try_pop(out)) {
      std::this_thread::yield();
      continue;
    }
    if (out.seq != expected || out.check != ~expected) {
      if (errors == 0) first_bad = expected;
      ++errors;
      expected = out.seq;  // resynchronise so one error does not cascade
    }
    ++expected;
  }
  producer.join();

  EXPECT_EQ(errors, 0u) << "first mismatch at seq " << first_bad;
  EXPECT_EQ(expected, kItems);
  EXPECT_FALSE(q.try_pop(out)) << "extra (duplicated) item after the last one";
  EXPECT_TRUE(q.empty());
}

}  // namespace
}  // namespace sai::realtime
