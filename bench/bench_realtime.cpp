// Micro-benchmarks of the real-time primitives (single thread: the cost of one operation
// without contention). Run: build/bench/bench_realtime [--benchmark_format=csv]
#include <benchmark/benchmark.h>

#include <array>
#include <cstdint>

#include "shared/filters/butterworth.hpp"
#include "shared/realtime/latency_histogram.hpp"
#include "shared/realtime/spsc_queue.hpp"
#include "shared/realtime/triple_buffer.hpp"

namespace {

using sai::filters::ButterworthDesign;
using sai::filters::ButterworthFilter;
using sai::realtime::LatencyHistogram;
using sai::realtime::SpscQueue;
using sai::realtime::TripleBuffer;

// A command-sized message (7 joints + header).
struct Command {
  std::uint64_t seq = 0;
  std::array<double, 7> q{};
};

// A state-snapshot-sized value.
struct Snapshot {
  std::uint64_t seq = 0;
  std::array<double, 32> data{};
};

void BM_SpscPushPop(benchmark::State& state) {
  static SpscQueue<Command, 1024> q;
  Command in;
  Command out;
  for (auto _ : state) {
    ++in.seq;
    benchmark::DoNotOptimize(q.try_push(in));
    benchmark::DoNotOptimize(q.try_pop(out));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SpscPushPop);

void BM_TripleBufferWriteUpdate(benchmark::State& state) {
  static TripleBuffer<Snapshot> tb;
  Snapshot s;
  for (auto _ : state) {
    ++s.seq;
    tb.write(s);
    benchmark::DoNotOptimize(tb.update());
    benchmark::DoNotOptimize(tb.read().seq);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TripleBufferWriteUpdate);

void BM_HistogramRecord(benchmark::State& state) {
  LatencyHistogram h(10000);
  std::int64_t ns = 0;
  for (auto _ : state) {
    ns = (ns + 7919) % 12'000'000;  // spread over the bins and into overflow
    h.record_ns(ns);
  }
  benchmark::DoNotOptimize(h.count());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_HistogramRecord);

void BM_Butterworth6ChannelApply(benchmark::State& state) {
  const int order = static_cast<int>(state.range(0));
  auto design = ButterworthDesign::lowpass(order, 100.0, 1.0);
  if (!design) {
    state.SkipWithError(design.error().message.c_str());
    return;
  }
  ButterworthFilter<6> filter(*design);
  const std::array<double, 6> raw{1.0, -2.0, 9.81, 0.1, 0.2, -0.3};
  std::array<double, 6> wrench{};
  for (auto _ : state) {
    wrench = raw;
    filter.apply(wrench);
    benchmark::DoNotOptimize(wrench);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Butterworth6ChannelApply)->Arg(2)->Arg(4)->Arg(8);

}  // namespace

BENCHMARK_MAIN();
