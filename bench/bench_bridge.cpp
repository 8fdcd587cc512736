// SAI bridge micro-benchmarks (issue 4 §7): the cost of an IMU-sized message — the payload of
// the dissertation's §3.3.1 bridge, a stamped 3-axis accelerometer + 3-axis gyro sample (6
// doubles + stamp + sequence) — through protobuf and ZeroMQ PUB/SUB over TCP loopback, the
// transport the author measured at 0.88 ms. Each round trip goes PUB -> SUB -> PUB -> SUB
// between two threads (ephemeral 127.0.0.1 ports); one-way latency = round trip / 2, with
// p50 / p99 over the run as counters. The full end-to-end path (operator -> sai-host -> sai-rt
// -> servo command applied) is measured by `saictl bench` against running processes.
#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include <benchmark/benchmark.h>

#include "proto/codec.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/stats/percentile.hpp"

namespace {

using namespace sai;

v1::Frame imu_frame(std::uint64_t seq) {
  v1::Frame f;
  auto* j = f.mutable_jog();  // 6 doubles + stamp + seq: the IMU sample's shape
  j->set_arm("imu");
  for (int k = 0; k < 6; ++k) j->add_velocity(0.1 * (k + 1) + 1e-3 * static_cast<double>(seq % 97));
  j->set_sample_seq(seq);
  j->set_sample_stamp_ns(static_cast<std::uint64_t>(realtime::monotonic_ns()));
  proto::stamp(f, "bench", seq);
  return f;
}

void BM_ImuEncodeDecode(benchmark::State& state) {
  std::uint64_t seq = 0;
  std::size_t bytes = 0;
  for (auto _ : state) {
    const auto s = proto::encode(imu_frame(++seq));
    auto f = proto::decode(s.data(), s.size());
    benchmark::DoNotOptimize(f);
    bytes = s.size();
  }
  state.counters["frame_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_ImuEncodeDecode);

void BM_ImuPubSubLoopback(benchmark::State& state) {
  zmq::context_t ctx(1);
  zmq::socket_t a_pub(ctx, zmq::socket_type::pub), a_sub(ctx, zmq::socket_type::sub);
  zmq::socket_t b_pub(ctx, zmq::socket_type::pub), b_sub(ctx, zmq::socket_type::sub);
  for (auto* s : {&a_pub, &a_sub, &b_pub, &b_sub}) s->set(zmq::sockopt::linger, 0);
  a_pub.bind("tcp://127.0.0.1:*");
  b_pub.bind("tcp://127.0.0.1:*");
  b_sub.set(zmq::sockopt::subscribe, "");
  a_sub.set(zmq::sockopt::subscribe, "");
  b_sub.connect(a_pub.get(zmq::sockopt::last_endpoint));
  a_sub.connect(b_pub.get(zmq::sockopt::last_endpoint));
  std::atomic<bool> stop{false};
  // Echo thread: decode, re-encode, publish back (what a bridge hop does).
  std::thread echo([&] {
    zmq::pollitem_t it[] = {{static_cast<void*>(b_sub), 0, ZMQ_POLLIN, 0}};
    while (!stop.load()) {
      zmq::poll(it, 1, std::chrono::milliseconds(20));
      zmq::message_t m;
      while (b_sub.recv(m, zmq::recv_flags::dontwait)) {
        auto f = proto::decode(m.data(), m.size());
        if (!f) continue;
        const auto s = proto::encode(*f);
        b_pub.send(zmq::buffer(s), zmq::send_flags::none);
      }
    }
  });
  // Slow-joiner: wait until the loop carries messages.
  zmq::pollitem_t it[] = {{static_cast<void*>(a_sub), 0, ZMQ_POLLIN, 0}};
  for (int i = 0; i < 200; ++i) {
    const auto s = proto::encode(imu_frame(0));
    a_pub.send(zmq::buffer(s), zmq::send_flags::none);
    zmq::poll(it, 1, std::chrono::milliseconds(10));
    zmq::message_t m;
    if (a_sub.recv(m, zmq::recv_flags::dontwait)) break;
  }
  zmq::message_t drain;
  while (a_sub.recv(drain, zmq::recv_flags::dontwait)) {
  }
  std::vector<double> one_way_us;
  std::uint64_t seq = 0, lost = 0;
  for (auto _ : state) {
    const auto t0 = realtime::monotonic_ns();
    const auto s = proto::encode(imu_frame(++seq));
    a_pub.send(zmq::buffer(s), zmq::send_flags::none);
    zmq::message_t m;
    zmq::poll(it, 1, std::chrono::milliseconds(1000));
    if (!a_sub.recv(m, zmq::recv_flags::dontwait)) {
      ++lost;
      continue;
    }
    auto f = proto::decode(m.data(), m.size());
    benchmark::DoNotOptimize(f);
    one_way_us.push_back(static_cast<double>(realtime::monotonic_ns() - t0) * 1e-3 / 2.0);
  }
  stop.store(true);
  echo.join();
  std::sort(one_way_us.begin(), one_way_us.end());
  if (!one_way_us.empty()) {
    state.counters["one_way_p50_us"] = stats::percentile(one_way_us, 50.0);
    state.counters["one_way_p99_us"] = stats::percentile(one_way_us, 99.0);
  }
  state.counters["author_ms"] = 0.88;  // dissertation §3.3.1, their setup
  state.counters["frame_bytes"] = static_cast<double>(proto::encode(imu_frame(1)).size());
  state.counters["lost"] = static_cast<double>(lost);
}
BENCHMARK(BM_ImuPubSubLoopback)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
