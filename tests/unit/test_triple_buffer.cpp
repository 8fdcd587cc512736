#include "shared/realtime/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

#include "support/alloc_counter.hpp"

namespace sai::realtime {
namespace {

// All fields carry the same counter: a torn read shows up as differing fields.
struct Snapshot {
  std::array<std::uint64_t, 16> fields{};
  void fill(std::uint64_t v) { fields.fill(v); }
  bool untorn() const {
    for (std::uint64_t f : fields) {
      if (f != fields[0]) return false;
    }
    return true;
  }
};

TEST(TripleBuffer, ReadsDefaultBeforeFirstPublish) {
  TripleBuffer<int> tb;
  EXPECT_FALSE(tb.update());
  EXPECT_EQ(tb.read(), 0);
  EXPECT_EQ(tb.published_count(), 0u);
}

TEST(TripleBuffer, InitialValueIsVisible) {
  TripleBuffer<int> tb(5);
  EXPECT_EQ(tb.read(), 5);
  EXPECT_FALSE(tb.update());
  EXPECT_EQ(tb.read(), 5);
}

TEST(TripleBuffer, UpdateReturnsTrueOnlyForNewData) {
  TripleBuffer<int> tb;
  tb.write(1);
  EXPECT_EQ(tb.published_count(), 1u);
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(tb.read(), 1);
  EXPECT_FALSE(tb.update());
  EXPECT_EQ(tb.read(), 1);  // keeps the last acquired value
}

TEST(TripleBuffer, LatestValueWins) {
  TripleBuffer<int> tb;
  tb.write(1);
  tb.write(2);
  tb.write(3);
  EXPECT_EQ(tb.published_count(), 3u);
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(tb.read(), 3);
  EXPECT_FALSE(tb.update());
}

TEST(TripleBuffer, WriteBufferAndPublish) {
  TripleBuffer<Snapshot> tb;
  tb.write_buffer().fill(9);
  EXPECT_FALSE(tb.update()) << "not visible before publish";
  tb.publish();
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(tb.read().fields[15], 9u);
}

TEST(TripleBuffer, ReadValueStableWhileWriterContinues) {
  TripleBuffer<int> tb;
  tb.write(10);
  ASSERT_TRUE(tb.update());
  const int& held = tb.read();
  for (int i = 0; i < 10; ++i) tb.write(100 + i);  // writer cycles the other two buffers
  EXPECT_EQ(held, 10);
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(tb.read(), 109);
}

TEST(TripleBuffer, ReadLatest) {
  TripleBuffer<int> tb;
  int out = -1;
  EXPECT_FALSE(tb.read_latest(out));
  EXPECT_EQ(out, 0);
  tb.write(4);
  EXPECT_TRUE(tb.read_latest(out));
  EXPECT_EQ(out, 4);
  EXPECT_FALSE(tb.read_latest(out));
  EXPECT_EQ(out, 4);
}

TEST(TripleBuffer, WriteUpdateDoNotAllocate) {
  TripleBuffer<Snapshot> tb;
  Snapshot s;
  Snapshot out;
  test::AllocationGuard g;
  for (std::uint64_t i = 0; i < 1000; ++i) {
    s.fill(i);
    tb.write(s);
    tb.write_buffer().fill(i);
    tb.publish();
    (void)tb.update();
    (void)tb.read_latest(out);
  }
  EXPECT_EQ(g.count(), 0u);
}

TEST(TripleBuffer, TwoThreadStressUntornAndMonotonic) {
  constexpr std::uint64_t kWrites = 1'000'000;
  auto owned = std::make_unique<TripleBuffer<Snapshot>>();  // fresh per run, off the stack
  TripleBuffer<Snapshot>& tb = *owned;
  std::atomic<bool> done{false};

  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kWrites; ++i) {
      tb.write_buffer().fill(i);
      tb.publish();
    }
    done.store(true, std::memory_order_release);
  });

  std::uint64_t last = 0;
  std::uint64_t torn = 0;
  std::uint64_t backwards = 0;
  std::uint64_t fresh_reads = 0;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    if (tb.update()) {
      ++fresh_reads;
      const Snapshot& s = tb.read();
      if (!s.untorn()) ++torn;
      if (s.fields[0] < last) ++backwards;
      last = s.fields[0];
    }
    if (finished) {
      // One final update after the writer is done must expose the last value.
      if (tb.update()) ++fresh_reads;
      if (!tb.read().untorn()) ++torn;
      if (tb.read().fields[0] < last) ++backwards;
      last = tb.read().fields[0];
      break;
    }
  }
  writer.join();

  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kWrites);
  EXPECT_EQ(tb.published_count(), kWrites);
  EXPECT_GT(fresh_reads, 0u);
}

}  // namespace
}  // namespace sai::realtime
